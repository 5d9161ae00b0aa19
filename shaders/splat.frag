// Adaptive splat fragment: square or disk, optionally Blinn-Phong lit.
#include "lighting.glsl"
uniform vec3 cameraPosition;
uniform int u_shape;    // 0: square, 1: disk

in vec3 v_color;
in vec3 v_normal;
in vec3 v_world;
in vec2 v_corner;
out vec4 fragColor;

void main() {
  if (u_shape == 1 && dot(v_corner, v_corner) > 1.0) discard;
  fragColor = vec4(shade(v_color, v_normal, v_world, cameraPosition), 1.0);
}
