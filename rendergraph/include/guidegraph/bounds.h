// An axis-aligned bounding box: the scene's extent, which some passes need without the scene.
#pragma once

#include <glm/glm.hpp>
#include <limits>

namespace guidegraph {

// Axis-aligned bounding box; empty when min > max.
struct Bounds3 {
  glm::vec3 min{std::numeric_limits<float>::infinity()};
  glm::vec3 max{-std::numeric_limits<float>::infinity()};

  bool empty() const { return min.x > max.x || min.y > max.y || min.z > max.z; }
  void extend(const glm::vec3& p) {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
  glm::vec3 center() const { return 0.5f * (min + max); }
  glm::vec3 diagonal() const { return max - min; }
};

}  // namespace guidegraph
