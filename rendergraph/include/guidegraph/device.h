// Headless Vulkan device: instance, one physical device, one queue that does graphics and
// compute, and the few services every pass needs (memory, one-off command submission).
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "guidegraph/error.h"

namespace guidegraph {

struct DeviceOptions {
  // Enable VK_LAYER_KHRONOS_validation and count every message it emits.
  bool validation = false;
  // With `validation`: also the layer's synchronization validation (hazards between commands
  // without a barrier are messages too). Slower; the tests and `--validate` turn it on.
  bool synchronizationValidation = false;
  // "auto" (a real GPU if present, else lavapipe), "lavapipe", "gpu" or an index into the
  // physical-device list. Empty means: the GUIDEGRAPH_DEVICE environment variable, else auto.
  // Ignored when the device is adopted from a host (ExternalDevice).
  std::string selection;
  // What errors call `selection` (the CLI says "--device"); empty: "DeviceOptions::selection".
  std::string selectionName;
  // Frames a host may have in flight on the GPU. Graph::record() for frame N reuses the
  // per-frame state (descriptor sets, timestamp queries) of frame N - framesInFlight, which
  // must have completed. Graph::execute() waits for each frame and works with any value.
  uint32_t framesInFlight = 1;
  // How shaders find ray hits: "auto" (VK_KHR_ray_query on a GPU that offers it, else the
  // storage-buffer BVH, which measured faster than lavapipe's ray queries), "bvh" (always the
  // BVH) or "ray-query" (an error where the device lacks it). Empty means: the
  // GUIDEGRAPH_TRACING environment variable, else auto.
  std::string tracing;
  // What errors call `tracing` (the CLI says "--tracing"); empty: "DeviceOptions::tracing".
  std::string tracingName;
};

// Handles a host created itself. A Device adopting them uses them and destroys none of them;
// it creates (and destroys) only its own command pool and, with validation, a debug messenger.
struct ExternalDevice {
  VkInstance instance = VK_NULL_HANDLE;  // created with apiVersion >= 1.3
  VkPhysicalDevice physicalDevice = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  // A queue of `queueFamily`, which must support graphics and compute. The runtime submits on
  // it only from Graph::execute() and one-off uploads/readbacks (scene upload, readTexture);
  // the host must not submit to it from another thread at the same time.
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t queueFamily = 0;
  // The pNext chain given to vkCreateDevice (VkPhysicalDeviceFeatures2 followed by
  // VkPhysicalDeviceVulkan11/12/13Features, in any order), so the runtime knows which optional
  // features it may use. synchronization2 and dynamicRendering must be enabled. Null: only
  // those two are assumed. DeviceFeatures below builds a suitable chain. Ray queries are used
  // only where the chain enables both rayQuery and accelerationStructure (and the host enabled
  // DeviceFeatures::extensions()).
  const void* enabledFeatures = nullptr;
};

// The features the runtime needs (synchronization2, dynamicRendering) and those it uses where
// supported (shaderFloat64, shaderInt64, scalarBlockLayout, bufferDeviceAddress, ...), for a
// host that creates the VkDevice itself: put chain() into VkDeviceCreateInfo::pNext, and pass
// it again as ExternalDevice::enabledFeatures. The host may enable more features in it.
class DeviceFeatures {
 public:
  // `rayQuery`: also enable VK_KHR_ray_query and VK_KHR_acceleration_structure where the
  // device has them (with bufferDeviceAddress, which building needs).
  explicit DeviceFeatures(VkPhysicalDevice physicalDevice, bool rayQuery = true);
  DeviceFeatures(const DeviceFeatures& other) { *this = other; }
  DeviceFeatures& operator=(const DeviceFeatures& other);

  // Links the structs below (features2 -> vulkan12 -> vulkan13 [-> accelerationStructure ->
  // rayQuery]) and returns the head.
  VkPhysicalDeviceFeatures2* chain();
  // Empty when the physical device has every required feature, else what it lacks.
  const std::string& missing() const { return missing_; }
  // Whether ray queries are enabled in the chain, and the device extensions that requires.
  bool rayQuery() const { return rayQuery_; }
  const std::vector<const char*>& extensions() const { return extensions_; }

  VkPhysicalDeviceFeatures2 features2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  VkPhysicalDeviceVulkan12Features vulkan12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  VkPhysicalDeviceVulkan13Features vulkan13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  VkPhysicalDeviceAccelerationStructureFeaturesKHR accelerationStructure{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR};
  VkPhysicalDeviceRayQueryFeaturesKHR rayQueryFeatures{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};

 private:
  std::string missing_;
  bool rayQuery_ = false;
  std::vector<const char*> extensions_;
};

// Whether a device could trace with ray queries (its extensions and features), before any
// device is created: what DeviceOptions::tracing "auto" chooses by.
bool supportsRayQuery(VkPhysicalDevice physicalDevice);

struct ValidationMessage {
  std::string severity;
  std::string text;
};

class Device {
 public:
  explicit Device(const DeviceOptions& options = {});
  // Adopts a host's instance, device and queue (see ExternalDevice). With
  // options.validation the host's instance must have VK_EXT_debug_utils enabled (and the
  // validation layer, for there to be messages); the runtime then records messages as above.
  explicit Device(const ExternalDevice& external, const DeviceOptions& options = {});
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physicalDevice() const { return physicalDevice_; }
  VkDevice handle() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queueFamily() const { return queueFamily_; }
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  std::string name() const { return properties_.deviceName; }
  bool isSoftware() const { return properties_.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU; }
  // Nanoseconds per timestamp tick; 0 if the queue has no timestamps.
  double timestampPeriodNs() const { return timestampPeriodNs_; }
  bool supportsFloat64() const { return float64_; }
  bool supportsBufferDeviceAddress() const { return bufferDeviceAddress_; }
  // True when shaders trace with VK_KHR_ray_query against acceleration structures (the scene
  // builds them); false when they walk the storage-buffer BVH. See DeviceOptions::tracing; a
  // device adopted from a host uses ray queries only where the host enabled them.
  bool usesRayQuery() const { return rayQuery_; }
  bool validationEnabled() const { return validation_; }
  // False for a Device adopted from a host: it destroys neither the device nor the instance.
  bool ownsHandles() const { return ownsHandles_; }
  uint32_t framesInFlight() const { return framesInFlight_; }

  uint32_t findMemoryType(uint32_t typeBits, VkMemoryPropertyFlags flags) const;
  // The largest single allocation the device allows (maxMemoryAllocationSize).
  uint64_t maxAllocationBytes() const { return maxAllocationBytes_; }
  // Throws Error when `bytes` in one allocation of a type in `typeBits` with `flags` cannot
  // succeed: over maxMemoryAllocationSize or over the size of the type's heap. `what` names
  // the allocation.
  void checkAllocation(uint64_t bytes, uint32_t typeBits, VkMemoryPropertyFlags flags,
                       const std::string& what) const;
  // `deviceAddress`: the memory backs buffers whose address shaders read
  // (VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT).
  VkDeviceMemory allocate(const VkMemoryRequirements& requirements, VkMemoryPropertyFlags flags,
                          bool deviceAddress = false);

  // Records with `record` into a fresh command buffer, submits it and waits.
  void submitAndWait(const std::function<void(VkCommandBuffer)>& record);
  VkCommandPool commandPool() const { return commandPool_; }

  // Marks the start of a frame whose previous frame has completed, so per-frame descriptor
  // pools can be recycled.
  void beginFrame() { ++frameCounter_; }
  uint64_t frameCounter() const { return frameCounter_; }

  // Validation messages seen since the device was created (or since the last clear).
  std::vector<ValidationMessage> validationMessages() const;
  void clearValidationMessages();

 private:
  static VkBool32 VKAPI_CALL debugCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                           VkDebugUtilsMessageTypeFlagsEXT types,
                                           const VkDebugUtilsMessengerCallbackDataEXT* data,
                                           void* user);
  // `label` is how messages name where the selection came from.
  void pickPhysicalDevice(const std::string& selection, const std::string& label);
  VkDebugUtilsMessengerCreateInfoEXT messengerCreateInfo();
  void createMessenger();
  void queryPhysicalDevice();  // properties, memory, the queue family's timestamps
  void createCommandPool();

  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physicalDevice_ = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memoryProperties_{};
  uint64_t maxAllocationBytes_ = ~uint64_t(0);
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queueFamily_ = 0;
  VkCommandPool commandPool_ = VK_NULL_HANDLE;
  double timestampPeriodNs_ = 0.0;
  bool float64_ = false;
  bool bufferDeviceAddress_ = false;
  bool rayQuery_ = false;
  bool validation_ = false;
  bool ownsHandles_ = true;
  uint32_t framesInFlight_ = 1;
  uint64_t frameCounter_ = 0;
  mutable std::mutex messagesMutex_;
  std::vector<ValidationMessage> messages_;
};

// Throws guidegraph::Error naming `what` when a Vulkan call fails.
void vkCheck(VkResult result, const char* what);

}  // namespace guidegraph
