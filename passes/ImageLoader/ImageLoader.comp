#version 460
// Copies the loaded image (linear RGBA floats in a host-visible buffer) into the output.
layout(local_size_x = 8, local_size_y = 8) in;
layout(binding = 0, std430) readonly buffer Pixels { vec4 values[]; } pixels;
layout(binding = 1, rgba32f) uniform writeonly image2D color;

layout(push_constant) uniform Constants {
  uint width;
  uint height;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= int(pc.width) || p.y >= int(pc.height)) return;
  imageStore(color, p, pixels.values[uint(p.y) * pc.width + uint(p.x)]);
}
