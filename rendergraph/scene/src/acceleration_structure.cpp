#include "acceleration_structure.h"

#include <chrono>
#include <cstring>
#include <string>

#include "guidegraph/device.h"
#include "guidegraph/error.h"

namespace guidegraph {

namespace {

template <typename F>
F deviceFunction(Device& device, const char* name) {
  auto f = reinterpret_cast<F>(vkGetDeviceProcAddr(device.handle(), name));
  if (!f) throw Error(std::string("ray queries: the driver does not export ") + name);
  return f;
}

VkDeviceAddress alignUp(VkDeviceAddress value, VkDeviceAddress alignment) {
  return alignment ? (value + alignment - 1) / alignment * alignment : value;
}

}  // namespace

SceneAccelerationStructure::DeviceBuffer SceneAccelerationStructure::createBuffer(
    uint64_t bytes, VkBufferUsageFlags usage, bool hostVisible) {
  DeviceBuffer b;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = bytes;
  info.usage = usage | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
  vkCheck(vkCreateBuffer(device_.handle(), &info, nullptr, &b.buffer),
          "vkCreateBuffer (ray query)");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_.handle(), b.buffer, &req);
  VkMemoryPropertyFlags flags =
      hostVisible ? VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
                  : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  b.memory = device_.allocate(req, flags, true);
  vkCheck(vkBindBufferMemory(device_.handle(), b.buffer, b.memory, 0), "vkBindBufferMemory");
  if (hostVisible) {
    vkCheck(vkMapMemory(device_.handle(), b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped), "vkMapMemory");
  }
  VkBufferDeviceAddressInfo address{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
  address.buffer = b.buffer;
  b.address = vkGetBufferDeviceAddress(device_.handle(), &address);
  return b;
}

void SceneAccelerationStructure::destroy(DeviceBuffer& b) {
  if (b.buffer) vkDestroyBuffer(device_.handle(), b.buffer, nullptr);
  if (b.memory) vkFreeMemory(device_.handle(), b.memory, nullptr);
  b = {};
}

SceneAccelerationStructure::SceneAccelerationStructure(Device& device,
                                                       std::span<const glm::vec3> positions,
                                                       std::span<const uint32_t> indices,
                                                       bool opaque)
    : device_(device) {
  // A throw leaves no destructor to run: what was created so far is released here.
  try {
    build(positions, indices, opaque);
  } catch (...) {
    release();
    throw;
  }
}

void SceneAccelerationStructure::build(std::span<const glm::vec3> positions,
                                       std::span<const uint32_t> indices, bool opaque) {
  Device& device = device_;
  // The build's inputs and scratch memory, freed on every way out of this function.
  struct Temporaries {
    SceneAccelerationStructure& owner;
    DeviceBuffer vertices, indices, instance, scratch;
    ~Temporaries() {
      for (DeviceBuffer* b : {&vertices, &indices, &instance, &scratch}) owner.destroy(*b);
    }
  } temporaries{*this, {}, {}, {}, {}};
  if (!device.usesRayQuery()) {
    throw Error("SceneAccelerationStructure: device " + device.name() +
                " was created without ray queries");
  }
  auto start = std::chrono::steady_clock::now();
  auto create = deviceFunction<PFN_vkCreateAccelerationStructureKHR>(
      device, "vkCreateAccelerationStructureKHR");
  auto sizes = deviceFunction<PFN_vkGetAccelerationStructureBuildSizesKHR>(
      device, "vkGetAccelerationStructureBuildSizesKHR");
  auto build = deviceFunction<PFN_vkCmdBuildAccelerationStructuresKHR>(
      device, "vkCmdBuildAccelerationStructuresKHR");
  auto addressOf = deviceFunction<PFN_vkGetAccelerationStructureDeviceAddressKHR>(
      device, "vkGetAccelerationStructureDeviceAddressKHR");
  destroyAccelerationStructure_ = deviceFunction<PFN_vkDestroyAccelerationStructureKHR>(
      device, "vkDestroyAccelerationStructureKHR");

  VkPhysicalDeviceAccelerationStructurePropertiesKHR limits{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_PROPERTIES_KHR};
  VkPhysicalDeviceProperties2 properties{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  properties.pNext = &limits;
  vkGetPhysicalDeviceProperties2(device.physicalDevice(), &properties);
  uint32_t triangleCount = uint32_t(indices.size() / 3);
  if (triangleCount > limits.maxPrimitiveCount) {
    throw Error("ray queries: " + std::to_string(triangleCount) + " triangles exceed the " +
                std::to_string(limits.maxPrimitiveCount) + " one geometry of " + device.name() +
                " may hold (force the BVH with GUIDEGRAPH_TRACING=bvh)");
  }

  // Build inputs in host-visible memory: read once by the builder, then freed.
  const VkBufferUsageFlags input =
      VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR;
  DeviceBuffer& vertexBuffer = temporaries.vertices;
  vertexBuffer = createBuffer(positions.size_bytes(), input, true);
  std::memcpy(vertexBuffer.mapped, positions.data(), positions.size_bytes());
  DeviceBuffer& indexBuffer = temporaries.indices;
  indexBuffer = createBuffer(indices.size_bytes(), input, true);
  std::memcpy(indexBuffer.mapped, indices.data(), indices.size_bytes());

  VkAccelerationStructureGeometryKHR triangles{
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  triangles.geometryType = VK_GEOMETRY_TYPE_TRIANGLES_KHR;
  triangles.flags = opaque ? VK_GEOMETRY_OPAQUE_BIT_KHR : 0;
  VkAccelerationStructureGeometryTrianglesDataKHR& data = triangles.geometry.triangles;
  data = {VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_TRIANGLES_DATA_KHR};
  data.vertexFormat = VK_FORMAT_R32G32B32_SFLOAT;
  data.vertexData.deviceAddress = vertexBuffer.address;
  data.vertexStride = sizeof(glm::vec3);
  data.maxVertex = uint32_t(positions.size()) - 1;
  data.indexType = VK_INDEX_TYPE_UINT32;
  data.indexData.deviceAddress = indexBuffer.address;

  // One instance, the identity, with back faces kept: the BVH path culls nothing either.
  DeviceBuffer& instanceBuffer = temporaries.instance;
  instanceBuffer = createBuffer(sizeof(VkAccelerationStructureInstanceKHR), input, true);
  VkAccelerationStructureGeometryKHR instances{
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
  instances.geometryType = VK_GEOMETRY_TYPE_INSTANCES_KHR;
  instances.geometry.instances = {
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_INSTANCES_DATA_KHR};
  instances.geometry.instances.data.deviceAddress = instanceBuffer.address;

  struct Level {
    VkAccelerationStructureGeometryKHR* geometry;
    VkAccelerationStructureTypeKHR type;
    uint32_t primitives;
    DeviceBuffer* storage;
    VkAccelerationStructureKHR* handle;
    VkAccelerationStructureBuildGeometryInfoKHR info{
        VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
    VkDeviceSize scratchBytes = 0;
  };
  Level levels[2] = {
      {&triangles, VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, triangleCount, &bottomBuffer_,
       &bottomLevel_},
      {&instances, VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR, 1, &topBuffer_, &topLevel_},
  };
  VkDeviceSize scratchBytes = 0;
  for (Level& level : levels) {
    level.info.type = level.type;
    level.info.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR;
    level.info.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
    level.info.geometryCount = 1;
    level.info.pGeometries = level.geometry;
    VkAccelerationStructureBuildSizesInfoKHR size{
        VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
    sizes(device.handle(), VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &level.info,
          &level.primitives, &size);
    *level.storage = createBuffer(size.accelerationStructureSize,
                                  VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR, false);
    bytes_ += size.accelerationStructureSize;
    VkAccelerationStructureCreateInfoKHR createInfo{
        VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_CREATE_INFO_KHR};
    createInfo.buffer = level.storage->buffer;
    createInfo.size = size.accelerationStructureSize;
    createInfo.type = level.type;
    vkCheck(create(device.handle(), &createInfo, nullptr, level.handle),
            "vkCreateAccelerationStructureKHR");
    level.info.dstAccelerationStructure = *level.handle;
    level.scratchBytes = size.buildScratchSize;
    scratchBytes = std::max(scratchBytes, size.buildScratchSize);
  }

  VkAccelerationStructureDeviceAddressInfoKHR bottomAddress{
      VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR};
  bottomAddress.accelerationStructure = bottomLevel_;
  VkAccelerationStructureInstanceKHR instance{};
  instance.transform.matrix[0][0] = instance.transform.matrix[1][1] =
      instance.transform.matrix[2][2] = 1.0f;
  instance.mask = 0xff;
  instance.flags = VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR;
  instance.accelerationStructureReference = addressOf(device.handle(), &bottomAddress);
  std::memcpy(instanceBuffer.mapped, &instance, sizeof instance);

  // One scratch buffer serves both builds, one after the other.
  VkDeviceSize alignment = limits.minAccelerationStructureScratchOffsetAlignment;
  DeviceBuffer& scratch = temporaries.scratch;
  scratch = createBuffer(scratchBytes + alignment, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, false);
  VkDeviceAddress scratchAddress = alignUp(scratch.address, alignment);
  device.submitAndWait([&](VkCommandBuffer cmd) {
    for (Level& level : levels) {
      level.info.scratchData.deviceAddress = scratchAddress;
      VkAccelerationStructureBuildRangeInfoKHR range{level.primitives, 0, 0, 0};
      const VkAccelerationStructureBuildRangeInfoKHR* ranges = &range;
      build(cmd, 1, &level.info, &ranges);
      // The top level reads the bottom level, and reuses its scratch memory; the shaders
      // that trace read the top level.
      VkMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
      barrier.srcStageMask = VK_PIPELINE_STAGE_2_ACCELERATION_STRUCTURE_BUILD_BIT_KHR;
      barrier.srcAccessMask = VK_ACCESS_2_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
      barrier.dstStageMask = VK_PIPELINE_STAGE_2_ACCELERATION_STRUCTURE_BUILD_BIT_KHR |
                             VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT |
                             VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT;
      barrier.dstAccessMask = VK_ACCESS_2_ACCELERATION_STRUCTURE_READ_BIT_KHR |
                              VK_ACCESS_2_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
      VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
      dependency.memoryBarrierCount = 1;
      dependency.pMemoryBarriers = &barrier;
      vkCmdPipelineBarrier2(cmd, &dependency);
    }
  });
  buildSeconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

SceneAccelerationStructure::~SceneAccelerationStructure() {
  release();
}

void SceneAccelerationStructure::release() {
  vkDeviceWaitIdle(device_.handle());
  if (destroyAccelerationStructure_) {
    if (topLevel_) destroyAccelerationStructure_(device_.handle(), topLevel_, nullptr);
    if (bottomLevel_) destroyAccelerationStructure_(device_.handle(), bottomLevel_, nullptr);
  }
  topLevel_ = bottomLevel_ = VK_NULL_HANDLE;
  destroy(topBuffer_);
  destroy(bottomBuffer_);
}

}  // namespace guidegraph
