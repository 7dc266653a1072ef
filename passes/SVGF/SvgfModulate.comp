#version 460
// SVGF stage 5: remodulation. color = diffuseAlbedo * diffuse + specularAlbedo * specular +
// emissive; anything non-finite becomes zero. The debug output holds the filtered variances
// and the history length.
#include "SVGF/svgf_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, rgba32f) uniform readonly image2D diffuseIn;
layout(binding = 1, rgba32f) uniform readonly image2D specularIn;
layout(binding = 2, rgba16f) uniform readonly image2D diffuseAlbedo;
layout(binding = 3, rgba16f) uniform readonly image2D specularAlbedo;
layout(binding = 4, rgba16f) uniform readonly image2D emissive;
layout(binding = 5, r32f) uniform readonly image2D historyLength;
layout(binding = 6, rgba32f) uniform writeonly image2D color;
layout(binding = 7, rgba32f) uniform writeonly image2D variance;

vec3 finiteOrZero(vec3 v) { return isFiniteVec(v) ? v : vec3(0.0); }

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, imageSize(color)))) return;
  vec4 d = imageLoad(diffuseIn, p);
  vec4 s = imageLoad(specularIn, p);
  vec3 radiance = finiteOrZero(imageLoad(diffuseAlbedo, p).rgb) * finiteOrZero(d.rgb) +
               finiteOrZero(imageLoad(specularAlbedo, p).rgb) * finiteOrZero(s.rgb) +
               finiteOrZero(imageLoad(emissive, p).rgb);
  imageStore(color, p, vec4(finiteOrZero(radiance), 1.0));
  vec3 debug = vec3(d.a, s.a, imageLoad(historyLength, p).x);
  imageStore(variance, p, vec4(finiteOrZero(debug), 1.0));
}
