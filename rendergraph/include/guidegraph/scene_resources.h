// What a graph and its passes need from the scene they render, as an interface, so the core
// builds without the scene code. GpuScene (guidegraph/gpu_scene.h, in guidegraph_scene)
// implements it; a host with its own scene representation may too.
#pragma once

#include <cstdint>

#include "guidegraph/bounds.h"
#include "guidegraph/camera.h"
#include "guidegraph/shader.h"

namespace guidegraph {

class ShaderProgram;

class SceneResources {
 public:
  virtual ~SceneResources() = default;

  // Defines every pass of a graph compiles with: the scene's features (HAS_SUN, ...).
  virtual ShaderDefines defines() const = 0;
  // The camera a graph starts from (Graph::setCamera replaces it).
  virtual Camera camera() const = 0;
  virtual uint32_t triangleCount() const = 0;
  // Bounds of all vertices, for passes that size world-space structures.
  virtual Bounds3 bounds() const = 0;
  // Binds every scene resource the program's shader declares (passes/common/scene.glsl).
  virtual void bind(ShaderProgram& program) const = 0;

 protected:
  SceneResources() = default;
  SceneResources(const SceneResources&) = default;
  SceneResources& operator=(const SceneResources&) = default;
};

}  // namespace guidegraph
