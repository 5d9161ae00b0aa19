// Blinn-Phong with one directional light, shared by the splat and mesh shaders.
// Colours are lit in the space they are stored in (sRGB); ambient, specular
// and shininess come packed in u_phong.
uniform int u_lighting;     // 0: colours as stored, 1: Blinn-Phong
uniform vec3 u_lightDir;    // towards the light, world space
uniform vec3 u_phong;       // (ambient, specular strength, shininess)

vec3 shade(vec3 albedo, vec3 n, vec3 world, vec3 eye) {
  if (u_lighting == 0) return albedo;
  vec3 v = normalize(eye - world);
  if (dot(n, n) < 0.25) n = v;  // no normal: lit as if facing the viewer
  n = normalize(n);
  vec3 l = normalize(u_lightDir);
  float diffuse = max(dot(n, l), 0.0);
  float spec = u_phong.y * pow(max(dot(n, normalize(l + v)), 0.0), u_phong.z);
  return albedo * (u_phong.x + (1.0 - u_phong.x) * diffuse) + vec3(spec);
}
