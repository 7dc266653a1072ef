#version 460
// PRECISION: 0 Kahan-compensated float, 1 double, 2 plain float.
#if PRECISION == 1
#extension GL_ARB_gpu_shader_fp64 : require
#endif

layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, INPUT_FORMAT) uniform readonly image2D input_;
layout(binding = 1, rgba32f) uniform writeonly image2D output_;
#if PRECISION == 1
layout(binding = 2, std430) buffer Sums { dvec4 values[]; } sum;
#else
layout(binding = 2, rgba32f) uniform image2D sum;
layout(binding = 3, rgba32f) uniform image2D compensation;
#endif

layout(push_constant) uniform Constants {
  uint count;    // frames in the mean, this one included
  uint add;      // 0 once maxFrames is reached
  uint enabled;  // 0: pass the input through
  uint width;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, imageSize(output_)))) return;
  vec4 value = imageLoad(input_, p);
  if (pc.enabled == 0u) {
    imageStore(output_, p, value);
    return;
  }
  bool first = pc.count <= 1u;
#if PRECISION == 1
  uint index = uint(p.y) * pc.width + uint(p.x);
  dvec4 total = first ? dvec4(0.0) : sum.values[index];
  if (pc.add != 0u) total += dvec4(value);
  sum.values[index] = total;
  imageStore(output_, p, vec4(total / double(max(pc.count, 1u))));
#else
  precise vec4 total = first ? vec4(0.0) : imageLoad(sum, p);
  precise vec4 c = first ? vec4(0.0) : imageLoad(compensation, p);
  if (pc.add != 0u) {
#if PRECISION == 0
    // Kahan summation; `precise` keeps the compiler from simplifying c away.
    precise vec4 y = value - c;
    precise vec4 t = total + y;
    c = (t - total) - y;
    total = t;
#else
    total += value;
#endif
  }
  imageStore(sum, p, total);
  imageStore(compensation, p, c);
  imageStore(output_, p, total / float(max(pc.count, 1u)));
#endif
}
