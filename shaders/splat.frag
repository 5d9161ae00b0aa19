// Adaptive splat fragment: square or disk, optionally Blinn-Phong lit.
// Alpha is the splat code (contract 1, SplatParams.CODE_EDGE): 1 at the point, falling
// linearly to CODE_EDGE at the splat's edge; the background is cleared to 0. A network
// with a fourth input channel reads it to tell where inside its square a pixel lies
// (at low density a square is tens of pixels wide) and what is a hole.
#include "lighting.glsl"
uniform vec3 cameraPosition;
uniform int u_shape;    // 0: square, 1: disk

in vec3 v_color;
in vec3 v_normal;
in vec3 v_world;
in vec2 v_corner;
out vec4 fragColor;

const float CODE_EDGE = 0.6;

void main() {
  float r = u_shape == 1 ? length(v_corner) : max(abs(v_corner.x), abs(v_corner.y));
  if (u_shape == 1 && r > 1.0) discard;
  r = min(r, 1.0);  // a square's corner coordinate may overshoot 1 by rounding
  fragColor = vec4(shade(v_color, v_normal, v_world, cameraPosition), 1.0 - (1.0 - CODE_EDGE) * r);
}
