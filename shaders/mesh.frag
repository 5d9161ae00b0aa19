// Dense "target" render: texture x base colour x vertex colour, alpha-tested
// cards (hair, brows, lashes), two-sided (clothes are thin), same lighting as
// the splats.
#include "lighting.glsl"
uniform vec3 cameraPosition;
uniform sampler2D u_texture;
uniform int u_hasTexture;     // 0: no texture (white)
uniform vec4 u_baseColor;     // RGBA multiplier of the material
uniform float u_alphaCutoff;  // fragments with alpha below it are discarded (negative: opaque part)

in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in vec3 v_color;
out vec4 fragColor;

void main() {
  vec4 albedo = u_baseColor * vec4(v_color, 1.0);
  if (u_hasTexture == 1) albedo *= texture(u_texture, v_uv);
  if (albedo.a < u_alphaCutoff) discard;

  vec3 n = v_normal;
  if (dot(n, n) < 1e-12) n = cross(dFdx(v_world), dFdy(v_world));  // flat face normal
  if (dot(n, n) > 1e-30) {
    n = normalize(n);
    if (dot(n, cameraPosition - v_world) < 0.0) n = -n;             // two-sided: face the viewer
  }
  fragColor = vec4(shade(albedo.rgb, n, v_world, cameraPosition), 1.0);
}
