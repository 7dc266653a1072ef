#version 460
// The density of the glass distribution under test per unit chart area, at the centres of a
// grid.x x grid.y grid over the chart (u in [0, 1], phi in [-pi, pi]).
#include "glass_directions.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

layout(std430, binding = 0) writeonly buffer Densities { float values[]; } densities;

void main() {
  uvec2 p = gl_GlobalInvocationID.xy;
  if (any(greaterThanEqual(p, pc.grid))) return;
  vec2 c = vec2((float(p.x) + 0.5) / float(pc.grid.x),
                -PI + TWO_PI * (float(p.y) + 0.5) / float(pc.grid.y));
  vec3 wi;
  float jacobian;
  float density = fromChart(c, wi, jacobian) ? distributionPdf(wi) * jacobian : 0.0;
  densities.values[p.y * pc.grid.x + p.x] = isFiniteFloat(density) ? density : 0.0;
}
