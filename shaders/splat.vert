// Adaptive splat: one instanced quad per point (contract 1, see SplatParams).
// The #version / precision header is prepended by the loader (Python: GLSL 330
// core, web: GLSL ES 3.00); this body is identical for both.
// Uniform names follow three.js, which sets them per eye in WebXR.
uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;
uniform vec3 cameraPosition;

uniform int u_law;      // 0: inverse (size = u_lam / dist), 1: poly
uniform float u_lam;
uniform vec2 u_clamp;   // poly: (a, b) clamp of the distance
uniform vec3 u_poly;    // poly: (c, d, e), size = c + d x + e x^2
uniform float u_scale;  // global size multiplier
uniform float u_density; // the cloud's point spacing / SplatParams.spacing (1: no density scaling)
uniform int u_orient;   // 0: face the normal (back faces culled), 1: face the camera
uniform float u_bend;   // 1: bend each splat over its point's curvature, 0: flat (SplatParams.bend)
uniform float u_dome;   // depth slope of the splat's dome: metres back per metre from its point (SplatParams.dome)

// A splat is a grid of SplatParams.patch x patch vertices (the hosts build it: corners in
// [-1, 1]^2, two triangles per cell), so that it can bend to the surface; flat, it is the plain
// 2 x 2 square.

// Per vertex: the patch corner in [-1, 1]^2 (named `position` because three.js
// draws as many vertices as its position attribute holds). Per instance: the point.
in vec3 position;
in vec3 center;
in vec3 color;
in vec3 normal;         // (0, 0, 0) when the cloud has no normals
in float curvature;     // 1/m, >= 0 (splat.curvature: convex curvature towards its neighbours)

#ifdef SKINNING
// Skinned humans (web viewer only; the Python renderer never defines SKINNING):
// linear blend skinning of the point and its normal, bone matrices read from
// three.js's bone texture (4 RGBA32F texels per matrix).
in vec4 skinIndex;
in vec4 skinWeight;
uniform mat4 bindMatrix;
uniform mat4 bindMatrixInverse;
uniform highp sampler2D boneTexture;
mat4 boneMatrix(float i) {
  int size = textureSize(boneTexture, 0).x;
  int j = int(i) * 4;
  int x = j % size;
  int y = j / size;
  return mat4(texelFetch(boneTexture, ivec2(x, y), 0), texelFetch(boneTexture, ivec2(x + 1, y), 0),
              texelFetch(boneTexture, ivec2(x + 2, y), 0), texelFetch(boneTexture, ivec2(x + 3, y), 0));
}
#endif

out vec3 v_color;
out vec3 v_normal;      // world space, zero when camera-facing
out vec3 v_world;
out vec2 v_corner;
out vec4 v_depth;       // clip (z, w) here, and their change per unit of v_corner's length pushed down the view ray

float splatSize(float dist) {
  if (u_law == 0) return u_lam / max(dist, 1e-6);
  float x = clamp(dist, u_clamp.x, u_clamp.y);
  return u_poly.x + u_poly.y * x + u_poly.z * x * x;
}

void main() {
  vec3 p = center;
  vec3 n0 = normal;
#ifdef SKINNING
  mat4 skin = bindMatrixInverse * (skinWeight.x * boneMatrix(skinIndex.x) + skinWeight.y * boneMatrix(skinIndex.y)
      + skinWeight.z * boneMatrix(skinIndex.z) + skinWeight.w * boneMatrix(skinIndex.w)) * bindMatrix;
  p = (skin * vec4(center, 1.0)).xyz;
  n0 = mat3(skin) * normal;
#endif
  vec3 c = (modelMatrix * vec4(p, 1.0)).xyz;
  vec3 n = mat3(modelMatrix) * n0;
  vec3 toEye = cameraPosition - c;
  float dist = length(toEye);
  float half_size = 0.5 * u_scale * u_density * splatSize(dist);

  vec3 right;
  vec3 up;
  if (u_orient == 0 && dot(n, n) > 1e-12) {
    n = normalize(n);
    if (dot(n, toEye) <= 0.0) {          // back face: a degenerate quad outside the clip volume
      gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
      v_color = color; v_normal = n; v_world = c; v_corner = position.xy; v_depth = vec4(0.0, 1.0, 0.0, 0.0);
      return;
    }
    vec3 ref = abs(n.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    right = normalize(cross(ref, n));
    up = cross(n, right);
  } else {                               // billboard aligned with the screen
    n = vec3(0.0);
    right = vec3(viewMatrix[0][0], viewMatrix[1][0], viewMatrix[2][0]);
    up = vec3(viewMatrix[0][1], viewMatrix[1][1], viewMatrix[2][1]);
  }
  // Bent: the tangent offset q maps onto the sphere of radius 1/k touching the surface at c,
  // sin(k|q|)/k along q and (1 - cos(k|q|))/k down the normal, k|q| clamped to a quarter turn:
  // a flat square reaches sqrt(R^2 + h^2) - R past the silhouette of a limb of radius R, a bent
  // one never past that sphere's (bench/bent.py). Flat where k|q| is small: the torso's squares.
  vec2 q = half_size * position.xy;
  float k = u_bend * curvature;
  float a = k * length(q);
  vec3 world = c + q.x * right + q.y * up;
  if (dot(n, n) > 0.0 && a > 1e-4) {
    float t = min(a, 1.5707963);
    world = c + (sin(t) / a) * (q.x * right + q.y * up) - ((1.0 - cos(t)) / k) * n;
  }
  gl_Position = projectionMatrix * viewMatrix * vec4(world, 1.0);
  v_color = color;
  v_normal = n;
  v_world = world;
  v_corner = position.xy;
  // The dome (splat.frag): a fragment at v_corner's length l lies u_dome * half_size * l further
  // down the ray from the eye to the point. Clip coordinates are linear in the world position, so
  // its clip (z, w) is v_depth.xy + l * v_depth.zw, exact under perspective-correct interpolation.
  vec4 push = projectionMatrix * viewMatrix * vec4(-toEye / dist, 0.0);
  v_depth = vec4(gl_Position.zw, (u_dome * half_size) * push.zw);
}
