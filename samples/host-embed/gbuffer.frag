#version 460
// Writes the eight targets guidegraph's GuidedPathTrace and Reproject read (docs/embedding.md
// lists their meaning): world position, normals facing the camera, material, emission, motion
// and linear depth.
layout(set = 0, binding = 0) uniform Camera {
  mat4 viewProjection;
  mat4 previousViewProjection;
  vec4 position;
  vec4 forward;
} camera;

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 2) flat in vec4 inFaceNormalSpecular;
layout(location = 3) flat in vec4 inBaseColorDoubleSided;
layout(location = 4) flat in vec4 inEmissionMetallic;
layout(location = 5) flat in float inRoughness;
layout(location = 6) in vec4 inClip;
layout(location = 7) in vec4 inPreviousClip;

layout(location = 0) out vec4 posW;
layout(location = 1) out vec4 normW;
layout(location = 2) out vec4 faceNormalW;
layout(location = 3) out vec4 baseColor;
layout(location = 4) out vec4 specRough;
layout(location = 5) out vec4 emissive;
layout(location = 6) out vec2 mvec;
layout(location = 7) out vec2 linearZ;

// NDC (+Y up with the flipped viewport) to UV with row 0 at the top.
vec2 toUv(vec4 clip) { return vec2(0.5 + 0.5 * clip.x / clip.w, 0.5 - 0.5 * clip.y / clip.w); }

void main() {
  vec3 view = normalize(inPosition - camera.position.xyz);
  vec3 ng = normalize(inFaceNormalSpecular.xyz);
  bool front = dot(ng, view) < 0.0;
  if (!front) ng = -ng;
  vec3 n = normalize(inNormal);
  if (dot(n, ng) < 0.0) n = -n;
  posW = vec4(inPosition, 1.0);
  normW = vec4(n, 0.0);
  faceNormalW = vec4(ng, 0.0);
  baseColor = vec4(inBaseColorDoubleSided.rgb, inEmissionMetallic.w);
  specRough = vec4(inFaceNormalSpecular.w, inRoughness, 0.0, 0.0);
  bool emits = front || inBaseColorDoubleSided.w > 0.5;
  emissive = vec4(emits ? inEmissionMetallic.rgb : vec3(0.0), 1.0);
  mvec = toUv(inPreviousClip) - toUv(inClip);
  float depth = dot(inPosition - camera.position.xyz, camera.forward.xyz);
  linearZ = vec2(depth, fwidth(depth));
}
