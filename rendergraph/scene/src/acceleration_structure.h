// The scene's triangles as Vulkan acceleration structures (one bottom level, one instance in
// the top level), for shaders that trace with VK_KHR_ray_query (SCENE_RAY_QUERY in
// passes/common/scene.glsl). Primitive indices are scene triangle indices.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <glm/glm.hpp>
#include <span>

namespace guidegraph {

class Device;

class SceneAccelerationStructure {
 public:
  // `positions` and `indices` (three per triangle) as the Scene holds them. `opaque`: no
  // triangle needs its alpha mask tested, so traversal never stops for candidates.
  SceneAccelerationStructure(Device& device, std::span<const glm::vec3> positions,
                             std::span<const uint32_t> indices, bool opaque);
  ~SceneAccelerationStructure();
  SceneAccelerationStructure(const SceneAccelerationStructure&) = delete;
  SceneAccelerationStructure& operator=(const SceneAccelerationStructure&) = delete;

  VkAccelerationStructureKHR topLevel() const { return topLevel_; }
  // Bytes of both levels (not counting the scratch memory, freed after the build).
  uint64_t bytes() const { return bytes_; }
  // Wall-clock seconds of the build on the device (the driver's builder), uploads included.
  double buildSeconds() const { return buildSeconds_; }

 private:
  struct DeviceBuffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceAddress address = 0;
    void* mapped = nullptr;
  };
  void build(std::span<const glm::vec3> positions, std::span<const uint32_t> indices, bool opaque);
  // Destroys both levels and their buffers (what exists of them).
  void release();
  DeviceBuffer createBuffer(uint64_t bytes, VkBufferUsageFlags usage, bool hostVisible);
  void destroy(DeviceBuffer& b);

  Device& device_;
  PFN_vkDestroyAccelerationStructureKHR destroyAccelerationStructure_ = nullptr;
  DeviceBuffer bottomBuffer_, topBuffer_;
  VkAccelerationStructureKHR bottomLevel_ = VK_NULL_HANDLE;
  VkAccelerationStructureKHR topLevel_ = VK_NULL_HANDLE;
  uint64_t bytes_ = 0;
  double buildSeconds_ = 0.0;
};

}  // namespace guidegraph
