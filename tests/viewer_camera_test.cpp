// The viewer's camera controller (samples/viewer/viewer_camera.h) without a window: fly keys
// move along the view by speed times seconds, mouse look keeps the up vector and stops short
// of the poles, orbit zooms about its target, and untouched controls change nothing.
#include "viewer_camera.h"

#include <gtest/gtest.h>

#include <cmath>

namespace guidegraph::test {
namespace {

using viewer::CameraController;
using viewer::CameraInput;
using viewer::CameraMode;

Camera tiltedCamera() {
  Camera c;
  c.position = {1.0f, 2.0f, 3.0f};
  c.target = c.position + glm::normalize(glm::vec3(0.6f, -0.3f, -1.0f));
  return c;
}

void expectNear(const glm::vec3& a, const glm::vec3& b, float tolerance = 1e-5f) {
  EXPECT_NEAR(a.x, b.x, tolerance);
  EXPECT_NEAR(a.y, b.y, tolerance);
  EXPECT_NEAR(a.z, b.z, tolerance);
}

TEST(ViewerCamera, FlyKeysMoveAlongTheViewBySpeedTimesSeconds) {
  Camera camera = tiltedCamera();
  const glm::vec3 start = camera.position, forward = camera.forward();
  CameraController controller;
  controller.aimFrom(camera);
  controller.speed = 2.0f;
  CameraInput input;
  input.forward = 1.0f;
  controller.update(camera, input, 0.25f);
  expectNear(camera.position, start + forward * 0.5f);
  expectNear(camera.forward(), forward);  // moving does not turn the camera

  // D strafes right, perpendicular to the view and to up; Shift is five times as fast.
  const glm::vec3 before = camera.position;
  input = {};
  input.right = 1.0f;
  input.fast = true;
  controller.update(camera, input, 0.1f);
  glm::vec3 step = camera.position - before;
  EXPECT_NEAR(glm::length(step), 5.0f * 2.0f * 0.1f, 1e-5f);
  EXPECT_NEAR(glm::dot(step, forward), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::dot(step, camera.up), 0.0f, 1e-5f);
  EXPECT_GT(glm::dot(step, glm::cross(forward, camera.up)), 0.0f);
}

TEST(ViewerCamera, UntouchedControlsLeaveTheCameraBitExact) {
  for (CameraMode mode : {CameraMode::Fly, CameraMode::Orbit, CameraMode::Path}) {
    Camera camera = tiltedCamera();
    const Camera original = camera;
    CameraController controller;
    controller.mode = mode;
    controller.aimFrom(camera);
    CameraInput input;
    input.cursorX = 40.0;  // the cursor moving without a button held is no drag
    controller.update(camera, input, 0.5f);
    input.cursorX = 90.0;
    controller.update(camera, input, 0.5f);
    EXPECT_EQ(camera.position, original.position) << int(mode);
    EXPECT_EQ(camera.target, original.target) << int(mode);
    EXPECT_EQ(camera.up, original.up) << int(mode);
  }
}

TEST(ViewerCamera, MouseLookKeepsUpAndStopsShortOfThePoles) {
  Camera camera = tiltedCamera();
  const glm::vec3 up = camera.up;
  CameraController controller;
  controller.aimFrom(camera);
  const float yaw = controller.yaw;
  CameraInput input;
  input.rotateHeld = true;
  input.cursorX = 100.0;
  input.cursorY = 100.0;
  controller.update(camera, input, 0.0f);  // the press itself does not rotate
  EXPECT_EQ(controller.yaw, yaw);

  input.cursorX = 200.0;  // 100 pixels right turns by 0.5 radians
  input.cursorY = -1e5;   // far up: the pitch stops at the limit
  controller.update(camera, input, 0.0f);
  EXPECT_NEAR(controller.yaw, yaw + 100.0f * CameraController::kRadiansPerPixel, 1e-6f);
  EXPECT_EQ(controller.pitch, CameraController::kMaxPitch);
  EXPECT_EQ(camera.up, up);
  EXPECT_NEAR(camera.forward().y, std::sin(CameraController::kMaxPitch), 1e-5f);

  input.cursorY = 1e5;  // far down
  controller.update(camera, input, 0.0f);
  EXPECT_EQ(controller.pitch, -CameraController::kMaxPitch);
  EXPECT_EQ(camera.up, up);
  EXPECT_NEAR(camera.forward().y, -std::sin(CameraController::kMaxPitch), 1e-5f);
  EXPECT_TRUE(std::isfinite(camera.position.x) && std::isfinite(camera.target.x));
}

TEST(ViewerCamera, OrbitZoomsAndTurnsAboutItsTarget) {
  Camera camera;
  camera.position = {0.0f, 0.0f, 4.0f};
  camera.target = {0.0f, 1.0f, 0.0f};
  const glm::vec3 target = camera.target;
  const float distance = glm::length(camera.target - camera.position);
  CameraController controller;
  controller.mode = CameraMode::Orbit;
  controller.aimFrom(camera);
  controller.scroll(1.0);  // one notch in: 0.9 of the distance
  controller.update(camera, CameraInput{}, 0.1f);
  EXPECT_EQ(camera.target, target);
  EXPECT_NEAR(glm::length(camera.position - target), 0.9f * distance, 1e-4f);

  CameraInput input;
  input.rotateHeld = true;
  controller.update(camera, input, 0.1f);
  input.cursorX = 300.0;
  controller.update(camera, input, 0.1f);
  EXPECT_EQ(camera.target, target);
  EXPECT_NEAR(glm::length(camera.position - target), 0.9f * distance, 1e-4f);

  // In fly mode the wheel changes the speed instead, within its bounds.
  controller.mode = CameraMode::Fly;
  controller.speed = 1.0f;
  controller.scroll(1.0);
  EXPECT_NEAR(controller.speed, 1.2f, 1e-6f);
  controller.scroll(-1000.0);
  EXPECT_EQ(controller.speed, 0.01f);
}

}  // namespace
}  // namespace guidegraph::test
