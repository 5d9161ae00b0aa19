// Adaptive splat fragment: square or disk, optionally Blinn-Phong lit, its depth a dome.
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
in vec4 v_depth;
uniform float u_dome;   // SplatParams.dome
out vec4 fragColor;

const float CODE_EDGE = 0.6;

void main() {
  float r = u_shape == 1 ? length(v_corner) : max(abs(v_corner.x), abs(v_corner.y));
  if (u_shape == 1 && r > 1.0) discard;
  // The dome: each fragment's depth pushed back in proportion to its distance from the point, so
  // where splats of one surface overlap the depth test keeps the nearest point's colour (a Voronoi
  // cell, as cones draw one) rather than whichever square is a hair in front; a surface a dome's
  // height behind still loses. Off (0), the flat square's own depth, byte for byte.
  if (u_dome > 0.0) {
    float l = length(v_corner);
    gl_FragDepth = 0.5 + 0.5 * (v_depth.x + l * v_depth.z) / (v_depth.y + l * v_depth.w);
  } else {
    gl_FragDepth = gl_FragCoord.z;
  }
  r = min(r, 1.0);  // a square's corner coordinate may overshoot 1 by rounding
  fragColor = vec4(shade(v_color, v_normal, v_world, cameraPosition), 1.0 - (1.0 - CODE_EDGE) * r);
}
