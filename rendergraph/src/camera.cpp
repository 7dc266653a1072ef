// Camera matrices.
#include "guidegraph/camera.h"

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace guidegraph {

glm::mat4 Camera::viewMatrix() const {
  return glm::lookAt(position, target, up);
}

glm::mat4 viewProjectionMatrix(const Camera& camera, float aspect) {
  // The image's aspect wins over a camera's stored one (glTF's aspectRatio is a hint), so a
  // square camera renders undistorted at any size. Reversed-Z with an infinite far plane:
  // depth = near / distance, so float depth keeps its precision far away, where a standard
  // projection makes nearby layers (the shader ball's shells) fight.
  float f = 1.0f / std::tan(glm::radians(camera.verticalFovDegrees) * 0.5f);
  glm::mat4 projection(0.0f);
  projection[0][0] = f / aspect;
  projection[1][1] = f;
  projection[2][3] = -1.0f;
  projection[3][2] = camera.zNear;
  return projection * camera.viewMatrix();
}

}  // namespace guidegraph
