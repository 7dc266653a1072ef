// The pinhole camera a graph renders from, and the per-frame data passes read about it
// (FrameData, bound as "frameData"). Part of the core: a graph needs a camera, not a scene.
#pragma once

#include <glm/glm.hpp>
#include <string>

namespace guidegraph {

// A pinhole camera.
struct Camera {
  std::string name;
  glm::vec3 position{0.0f};
  glm::vec3 target{0.0f, 0.0f, -1.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float verticalFovDegrees = 45.0f;
  float aspectRatio = 0.0f;  // 0 = use the framebuffer's
  float zNear = 0.01f;
  float zFar = 0.0f;  // 0 = infinite

  glm::vec3 forward() const { return glm::normalize(target - position); }
  // Right-handed view matrix (camera looks down -Z), as glm::lookAt.
  glm::mat4 viewMatrix() const;
};

// Mirrors FrameData in passes/common/frame.glsl (std430).
struct FrameData {
  glm::mat4 viewProjection;
  glm::mat4 previousViewProjection;
  glm::vec4 cameraPosition;  // xyz, w = tan(vertical fov / 2)
  glm::vec4 cameraForward;   // unit
  glm::vec4
      cameraRight;     // scaled by aspect * tan(fov / 2): pixel rays are forward + x right + y up
  glm::vec4 cameraUp;  // scaled by tan(fov / 2)
  glm::vec4 previousCameraPosition;
  glm::uvec4 frameInfo;  // width, height, frame, seed
  glm::vec4 depthRange;  // near, 0 (the far plane is at infinity)
};

// Vulkan-convention (depth 0..1, +Y up in NDC with the flipped viewport) matrices; `aspect`
// (the image's) is used rather than the camera's stored aspect ratio. Reversed-Z, infinite far
// plane: depth is 1 at the near plane and 0 at infinity.
glm::mat4 viewProjectionMatrix(const Camera& camera, float aspect);

}  // namespace guidegraph
