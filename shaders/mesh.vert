// Dense "target" render of a textured mesh (one draw per MeshPart).
// The #version / precision header is prepended by the loader (Python: GLSL 330
// core, web: GLSL ES 3.00); this body is identical for both.
uniform mat4 modelMatrix;
uniform mat4 viewMatrix;
uniform mat4 projectionMatrix;

in vec3 position;
in vec3 normal;         // (0, 0, 0) when the part has no normals: face normals are used
in vec2 uv;
in vec3 color;          // vertex colour, (1, 1, 1) when the part has none

out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out vec3 v_color;

void main() {
  vec4 world = modelMatrix * vec4(position, 1.0);
  v_world = world.xyz;
  v_normal = mat3(modelMatrix) * normal;
  v_uv = uv;
  v_color = color;
  gl_Position = projectionMatrix * viewMatrix * world;
}
