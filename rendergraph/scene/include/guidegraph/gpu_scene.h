// A Scene uploaded for shaders: geometry, BVH, materials, texture atlas, lights and their
// sampling tables, in storage buffers and textures that passes bind by name.
#pragma once

#include <glm/glm.hpp>
#include <memory>
#include <string>
#include <vector>

#include "guidegraph/bvh.h"
#include "guidegraph/resource.h"
#include "guidegraph/scene.h"
#include "guidegraph/scene_resources.h"
#include "guidegraph/shader.h"

namespace guidegraph {

class Device;
class ShaderProgram;
class SceneAccelerationStructure;

// Mirrors `SceneInfo` in passes/common/scene.glsl (std430).
struct GpuSceneInfo {
  glm::vec4 sunDirection;       // xyz towards the sun, w = cos of the disc's half angle
  glm::vec4 sunRadiance;        // rgb, w = solid angle of the disc
  glm::vec4 environmentParams;  // x intensity, y rotation (radians), z width, w height
  glm::uvec4 counts;            // triangles, emissive triangles, punctual lights, texture layers
  glm::vec4 sceneBounds;        // xyz centre, w radius of the bounding sphere
  glm::uvec4 addresses[2];      // buffer addresses of vertices, triangles, nodes, BVH triangles
};

struct GpuSceneOptions {
  // Read geometry and BVH through buffer device addresses even when descriptors would do
  // (they are used anyway for arrays beyond the device's storage-buffer range).
  bool forceBufferAddresses = false;
};

class GpuScene : public SceneResources {
 public:
  GpuScene(Device& device, std::shared_ptr<const Scene> scene, const GpuSceneOptions& options = {});
  ~GpuScene() override;
  GpuScene(const GpuScene&) = delete;
  GpuScene& operator=(const GpuScene&) = delete;

  const Scene& scene() const { return *scene_; }
  const SceneFeatures& features() const { return features_; }
  // Features as shader defines; `forceAllFeatures` compiles every effect in (for tests and the
  // cost comparison of shader permutations).
  ShaderDefines defines() const override;
  void setForceAllFeatures(bool force) { forceAll_ = force; }
  // The scene's camera, triangle count and bounds (what SceneResources offers passes).
  Camera camera() const override { return scene_->camera; }
  uint32_t triangleCount() const override { return uint32_t(scene_->triangleCount()); }
  Bounds3 bounds() const override { return scene_->bounds; }
  // The storage-buffer BVH the shaders walk; empty (no nodes, build time 0) with ray queries,
  // where the driver's acceleration structure replaces it.
  const Bvh& bvh() const { return bvh_; }
  double bvhBuildSeconds() const { return bvh_.stats.buildSeconds; }
  // Whether shaders trace with ray queries (Device::usesRayQuery(): the SCENE_RAY_QUERY define
  // and the `sceneAccel` acceleration structure) rather than walking the BVH's buffers.
  bool usesRayQuery() const { return accelerationStructure_ != nullptr; }
  // Wall-clock seconds the driver took to build the acceleration structures (0 without).
  double accelerationStructureBuildSeconds() const;

  // Binds every scene resource the program's shader declares (sceneInfo, vertices,
  // triangles, bvhNodes, bvhTriangles or sceneAccel, materials, emissiveTriangles, emissiveAlias,
  // lights, environmentAlias, textureAtlas, environmentMap).
  void bind(ShaderProgram& program) const override;
  Buffer* buffer(const std::string& name);
  Texture* texture(const std::string& name);
  // Moves or recolours the sun between frames (a light that changes while the geometry does
  // not). The scene must have had a sun when uploaded: its define is compiled in. Waits for
  // the device.
  void setSun(const Sun& sun);

 private:
  struct Allocation;
  Buffer& upload(const std::string& name, const void* data, size_t bytes,
                 bool deviceAddress = false);
  bool useAddresses_ = false;
  Texture& uploadTexture(const std::string& name, Format format, uint32_t width, uint32_t height,
                         uint32_t layers, const void* data, size_t bytes, VkSampler sampler);

  Device& device_;
  std::shared_ptr<const Scene> scene_;
  SceneFeatures features_;
  bool forceAll_ = false;
  Bvh bvh_;
  std::unique_ptr<SceneAccelerationStructure> accelerationStructure_;
  std::vector<std::unique_ptr<Allocation>> allocations_;
  std::vector<std::pair<std::string, Buffer*>> buffers_;
  std::vector<std::pair<std::string, Texture*>> textures_;
  VkSampler repeatSampler_ = VK_NULL_HANDLE;
  VkSampler clampSampler_ = VK_NULL_HANDLE;
};

}  // namespace guidegraph
