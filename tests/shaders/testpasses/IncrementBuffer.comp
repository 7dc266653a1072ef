#version 460
// count[i] = previous[i] + 1 (a history buffer starts as zeros, so frame n holds n)
layout(local_size_x = 64) in;
layout(binding = 0, std430) readonly buffer Previous { uint v[]; } previous;
layout(binding = 1, std430) writeonly buffer Count { uint v[]; } count;
layout(push_constant) uniform Constants { uint size; } pc;
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= pc.size) return;
  count.v[i] = previous.v[i] + 1u;
}
