#include "guidegraph/device.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <string_view>

namespace guidegraph {

void vkCheck(VkResult result, const char* what) {
  if (result != VK_SUCCESS) {
    throw Error(std::string(what) + " failed (VkResult " + std::to_string(result) + ")");
  }
}

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

bool hasLayer(const char* name) {
  uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> layers(count);
  vkEnumerateInstanceLayerProperties(&count, layers.data());
  return std::any_of(layers.begin(), layers.end(), [&](const VkLayerProperties& l) {
    return std::strcmp(l.layerName, name) == 0;
  });
}

bool hasInstanceExtension(const char* name) {
  uint32_t count = 0;
  vkEnumerateInstanceExtensionProperties(nullptr, &count, nullptr);
  std::vector<VkExtensionProperties> extensions(count);
  vkEnumerateInstanceExtensionProperties(nullptr, &count, extensions.data());
  return std::any_of(extensions.begin(), extensions.end(), [&](const VkExtensionProperties& e) {
    return std::strcmp(e.extensionName, name) == 0;
  });
}

bool hasDeviceExtension(VkPhysicalDevice physicalDevice, const char* name) {
  uint32_t count = 0;
  vkEnumerateDeviceExtensionProperties(physicalDevice, nullptr, &count, nullptr);
  std::vector<VkExtensionProperties> extensions(count);
  vkEnumerateDeviceExtensionProperties(physicalDevice, nullptr, &count, extensions.data());
  return std::any_of(extensions.begin(), extensions.end(), [&](const VkExtensionProperties& e) {
    return std::strcmp(e.extensionName, name) == 0;
  });
}

const char* const kRayQueryExtensions[] = {VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME,
                                           VK_KHR_RAY_QUERY_EXTENSION_NAME,
                                           VK_KHR_DEFERRED_HOST_OPERATIONS_EXTENSION_NAME};

enum class TracingMode { Auto, Bvh, RayQuery };

struct Tracing {
  TracingMode mode;
  std::string label;  // where the choice came from, for errors
};

// Whether shaders trace with ray queries on a device that has them. "auto" uses them on GPUs
// only: on lavapipe (Mesa 25.0) they measured 2-6x slower than the storage-buffer BVH on the
// shipped Sponza and shader ball, whose driver-built trees are poorer than our SAH BVH
// (docs/results/performance.md).
bool wantsRayQuery(TracingMode mode, const VkPhysicalDeviceProperties& properties) {
  if (mode == TracingMode::Auto) return properties.deviceType != VK_PHYSICAL_DEVICE_TYPE_CPU;
  return mode == TracingMode::RayQuery;
}

// DeviceOptions::tracing, else GUIDEGRAPH_TRACING, else auto.
Tracing tracingOf(const DeviceOptions& options) {
  std::string value = options.tracing;
  std::string label = options.tracingName.empty() ? "DeviceOptions::tracing" : options.tracingName;
  if (value.empty()) {
    const char* env = std::getenv("GUIDEGRAPH_TRACING");
    value = env ? env : "auto";
    label = "GUIDEGRAPH_TRACING";
  }
  if (value == "auto") return {TracingMode::Auto, label};
  if (value == "bvh") return {TracingMode::Bvh, label};
  if (value == "ray-query") return {TracingMode::RayQuery, label};
  throw Error(label + " '" + value + "': expected auto, bvh or ray-query");
}

std::string deviceTypeName(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return "CPU";
    default:
      return "other";
  }
}

}  // namespace

VkBool32 VKAPI_CALL Device::debugCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                          VkDebugUtilsMessageTypeFlagsEXT,
                                          const VkDebugUtilsMessengerCallbackDataEXT* data,
                                          void* user) {
  auto* self = static_cast<Device*>(user);
  std::string level =
      (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "error" : "warning";
  std::lock_guard lock(self->messagesMutex_);
  self->messages_.push_back({level, data->pMessage ? data->pMessage : ""});
  return VK_FALSE;
}

bool supportsRayQuery(VkPhysicalDevice physicalDevice) {
  for (const char* name : kRayQueryExtensions) {
    if (!hasDeviceExtension(physicalDevice, name)) return false;
  }
  VkPhysicalDeviceRayQueryFeaturesKHR rayQuery{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
  VkPhysicalDeviceAccelerationStructureFeaturesKHR accelerationStructure{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR};
  accelerationStructure.pNext = &rayQuery;
  VkPhysicalDeviceVulkan12Features vulkan12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  vulkan12.pNext = &accelerationStructure;
  VkPhysicalDeviceFeatures2 features2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  features2.pNext = &vulkan12;
  vkGetPhysicalDeviceFeatures2(physicalDevice, &features2);
  return rayQuery.rayQuery && accelerationStructure.accelerationStructure &&
         vulkan12.bufferDeviceAddress;
}

DeviceFeatures::DeviceFeatures(VkPhysicalDevice physicalDevice, bool rayQuery) {
  VkPhysicalDeviceFeatures supported{};
  vkGetPhysicalDeviceFeatures(physicalDevice, &supported);
  VkPhysicalDeviceVulkan13Features supported13{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  VkPhysicalDeviceVulkan12Features supported12{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
  supported12.pNext = &supported13;
  VkPhysicalDeviceFeatures2 supported2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  supported2.pNext = &supported12;
  vkGetPhysicalDeviceFeatures2(physicalDevice, &supported2);
  if (!supported13.synchronization2 || !supported13.dynamicRendering) {
    missing_ = "synchronization2 or dynamicRendering";
  }
  // Only what the passes use, and only where supported, so stock drivers all work.
  features2.features.shaderFloat64 = supported.shaderFloat64;
  features2.features.shaderInt64 = supported.shaderInt64;
  features2.features.fragmentStoresAndAtomics = supported.fragmentStoresAndAtomics;
  features2.features.shaderStorageImageExtendedFormats =
      supported.shaderStorageImageExtendedFormats;
  vulkan12.scalarBlockLayout = supported12.scalarBlockLayout;
  vulkan12.hostQueryReset = supported12.hostQueryReset;
  vulkan12.bufferDeviceAddress = supported12.bufferDeviceAddress;
  vulkan13.synchronization2 = VK_TRUE;
  vulkan13.dynamicRendering = VK_TRUE;
  if (rayQuery && supportsRayQuery(physicalDevice)) {
    rayQuery_ = true;
    accelerationStructure.accelerationStructure = VK_TRUE;
    rayQueryFeatures.rayQuery = VK_TRUE;
    extensions_.assign(std::begin(kRayQueryExtensions), std::end(kRayQueryExtensions));
  }
  chain();
}

DeviceFeatures& DeviceFeatures::operator=(const DeviceFeatures& other) {
  features2 = other.features2;
  vulkan12 = other.vulkan12;
  vulkan13 = other.vulkan13;
  accelerationStructure = other.accelerationStructure;
  rayQueryFeatures = other.rayQueryFeatures;
  missing_ = other.missing_;
  rayQuery_ = other.rayQuery_;
  extensions_ = other.extensions_;
  chain();
  return *this;
}

VkPhysicalDeviceFeatures2* DeviceFeatures::chain() {
  features2.pNext = &vulkan12;
  vulkan12.pNext = &vulkan13;
  vulkan13.pNext = rayQuery_ ? &accelerationStructure : nullptr;
  accelerationStructure.pNext = &rayQueryFeatures;
  rayQueryFeatures.pNext = nullptr;
  return &features2;
}

// Warnings and errors of every type go to debugCallback, which records them on this device.
VkDebugUtilsMessengerCreateInfoEXT Device::messengerCreateInfo() {
  VkDebugUtilsMessengerCreateInfoEXT messengerInfo{
      VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messengerInfo.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                                  VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messengerInfo.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                              VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                              VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messengerInfo.pfnUserCallback = &Device::debugCallback;
  messengerInfo.pUserData = this;
  return messengerInfo;
}

void Device::createMessenger() {
  VkDebugUtilsMessengerCreateInfoEXT messengerInfo = messengerCreateInfo();
  auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
      vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
  if (!create) {
    throw Error(
        "validation requested but the instance lacks VK_EXT_debug_utils (a host that creates "
        "the instance must enable it, and VK_LAYER_KHRONOS_validation)");
  }
  vkCheck(create(instance_, &messengerInfo, nullptr, &messenger_), "debug messenger");
}

void Device::queryPhysicalDevice() {
  vkGetPhysicalDeviceProperties(physicalDevice_, &properties_);
  vkGetPhysicalDeviceMemoryProperties(physicalDevice_, &memoryProperties_);
  VkPhysicalDeviceMaintenance3Properties maintenance3{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceProperties2 properties2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  properties2.pNext = &maintenance3;
  vkGetPhysicalDeviceProperties2(physicalDevice_, &properties2);
  if (maintenance3.maxMemoryAllocationSize)
    maxAllocationBytes_ = maintenance3.maxMemoryAllocationSize;
  if (VK_API_VERSION_MINOR(properties_.apiVersion) < 3 &&
      VK_API_VERSION_MAJOR(properties_.apiVersion) == 1) {
    throw Error("device " + name() + " supports Vulkan " +
                std::to_string(VK_API_VERSION_MAJOR(properties_.apiVersion)) + "." +
                std::to_string(VK_API_VERSION_MINOR(properties_.apiVersion)) +
                ", guidegraph needs 1.3");
  }
}

void Device::createCommandPool() {
  VkCommandPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  poolInfo.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  poolInfo.queueFamilyIndex = queueFamily_;
  vkCheck(vkCreateCommandPool(device_, &poolInfo, nullptr, &commandPool_), "vkCreateCommandPool");
}

Device::Device(const DeviceOptions& options)
    : validation_(options.validation), framesInFlight_(std::max(1u, options.framesInFlight)) {
  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  if (validation_) {
    if (!hasLayer(kValidationLayer)) {
      throw Error(std::string("validation requested but ") + kValidationLayer +
                  " is not installed (Debian package vulkan-validationlayers)");
    }
    layers.push_back(kValidationLayer);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateFlags instanceFlags = 0;
  if (hasInstanceExtension(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME)) {
    extensions.push_back(VK_KHR_PORTABILITY_ENUMERATION_EXTENSION_NAME);
    instanceFlags |= VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR;
  }

  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "guidegraph";
  app.pEngineName = "guidegraph";
  app.apiVersion = VK_API_VERSION_1_3;

  VkDebugUtilsMessengerCreateInfoEXT messengerInfo = messengerCreateInfo();

  VkInstanceCreateInfo instanceInfo{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  instanceInfo.flags = instanceFlags;
  instanceInfo.pApplicationInfo = &app;
  instanceInfo.enabledLayerCount = uint32_t(layers.size());
  instanceInfo.ppEnabledLayerNames = layers.data();
  instanceInfo.enabledExtensionCount = uint32_t(extensions.size());
  instanceInfo.ppEnabledExtensionNames = extensions.data();
  // Also catch messages from instance creation itself.
  if (validation_) instanceInfo.pNext = &messengerInfo;
  VkValidationFeatureEnableEXT syncValidation =
      VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  VkValidationFeaturesEXT validationFeatures{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  validationFeatures.enabledValidationFeatureCount = 1;
  validationFeatures.pEnabledValidationFeatures = &syncValidation;
  if (validation_ && options.synchronizationValidation) {
    validationFeatures.pNext = instanceInfo.pNext;
    instanceInfo.pNext = &validationFeatures;
  }
  vkCheck(vkCreateInstance(&instanceInfo, nullptr, &instance_), "vkCreateInstance");

  if (validation_) createMessenger();

  std::string selection = options.selection;
  std::string label =
      options.selectionName.empty() ? "DeviceOptions::selection" : options.selectionName;
  if (selection.empty()) {
    const char* env = std::getenv("GUIDEGRAPH_DEVICE");
    selection = env ? env : "auto";
    label = "GUIDEGRAPH_DEVICE";
  }
  pickPhysicalDevice(selection, label);
  queryPhysicalDevice();

  uint32_t familyCount = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice_, &familyCount, nullptr);
  std::vector<VkQueueFamilyProperties> families(familyCount);
  vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice_, &familyCount, families.data());
  bool found = false;
  for (uint32_t i = 0; i < familyCount; ++i) {
    VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
    if ((families[i].queueFlags & need) == need) {
      queueFamily_ = i;
      found = true;
      if (families[i].timestampValidBits > 0) {
        timestampPeriodNs_ = properties_.limits.timestampPeriod;
      }
      break;
    }
  }
  if (!found) throw Error("device " + name() + " has no queue with graphics and compute");

  Tracing tracing = tracingOf(options);
  if (tracing.mode == TracingMode::RayQuery && !supportsRayQuery(physicalDevice_)) {
    throw Error(tracing.label + "=ray-query but device " + name() +
                " lacks VK_KHR_ray_query or VK_KHR_acceleration_structure (use auto or bvh)");
  }
  DeviceFeatures features(physicalDevice_, wantsRayQuery(tracing.mode, properties_));
  if (!features.missing().empty()) {
    throw Error("device " + name() + " lacks " + features.missing());
  }
  float64_ = features.features2.features.shaderFloat64;
  bufferDeviceAddress_ = features.vulkan12.bufferDeviceAddress;
  rayQuery_ = features.rayQuery();

  float priority = 1.0f;
  VkDeviceQueueCreateInfo queueInfo{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queueInfo.queueFamilyIndex = queueFamily_;
  queueInfo.queueCount = 1;
  queueInfo.pQueuePriorities = &priority;
  VkDeviceCreateInfo deviceInfo{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  deviceInfo.pNext = features.chain();
  deviceInfo.queueCreateInfoCount = 1;
  deviceInfo.pQueueCreateInfos = &queueInfo;
  deviceInfo.enabledExtensionCount = uint32_t(features.extensions().size());
  deviceInfo.ppEnabledExtensionNames = features.extensions().data();
  vkCheck(vkCreateDevice(physicalDevice_, &deviceInfo, nullptr, &device_), "vkCreateDevice");
  vkGetDeviceQueue(device_, queueFamily_, 0, &queue_);
  createCommandPool();
}

Device::Device(const ExternalDevice& external, const DeviceOptions& options)
    : validation_(options.validation),
      ownsHandles_(false),
      framesInFlight_(std::max(1u, options.framesInFlight)) {
  if (!external.instance || !external.physicalDevice || !external.device || !external.queue) {
    throw Error("ExternalDevice: instance, physicalDevice, device and queue must all be set (got " +
                std::string(external.instance ? "" : "no instance ") +
                (external.physicalDevice ? "" : "no physicalDevice ") +
                (external.device ? "" : "no device ") + (external.queue ? "" : "no queue") + ")");
  }
  instance_ = external.instance;
  physicalDevice_ = external.physicalDevice;
  device_ = external.device;
  queue_ = external.queue;
  queueFamily_ = external.queueFamily;
  queryPhysicalDevice();

  uint32_t familyCount = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice_, &familyCount, nullptr);
  std::vector<VkQueueFamilyProperties> families(familyCount);
  vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice_, &familyCount, families.data());
  VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
  if (queueFamily_ >= familyCount || (families[queueFamily_].queueFlags & need) != need) {
    throw Error("ExternalDevice: queue family " + std::to_string(queueFamily_) + " of " + name() +
                (queueFamily_ >= familyCount ? " does not exist"
                                             : " lacks graphics and compute, which guidegraph "
                                               "needs on one queue"));
  }
  if (families[queueFamily_].timestampValidBits > 0) {
    timestampPeriodNs_ = properties_.limits.timestampPeriod;
  }

  // Read what the host enabled from its vkCreateDevice chain.
  bool sync2 = false, dynamicRendering = false, rayQuery = false, accelerationStructure = false;
  for (auto* s = static_cast<const VkBaseInStructure*>(external.enabledFeatures); s; s = s->pNext) {
    if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2) {
      float64_ = reinterpret_cast<const VkPhysicalDeviceFeatures2*>(s)->features.shaderFloat64;
    } else if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES) {
      bufferDeviceAddress_ =
          reinterpret_cast<const VkPhysicalDeviceVulkan12Features*>(s)->bufferDeviceAddress;
    } else if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES) {
      auto* f = reinterpret_cast<const VkPhysicalDeviceVulkan13Features*>(s);
      sync2 = f->synchronization2;
      dynamicRendering = f->dynamicRendering;
    } else if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SYNCHRONIZATION_2_FEATURES) {
      sync2 =
          sync2 ||
          reinterpret_cast<const VkPhysicalDeviceSynchronization2Features*>(s)->synchronization2;
    } else if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DYNAMIC_RENDERING_FEATURES) {
      dynamicRendering =
          dynamicRendering ||
          reinterpret_cast<const VkPhysicalDeviceDynamicRenderingFeatures*>(s)->dynamicRendering;
    } else if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR) {
      rayQuery = reinterpret_cast<const VkPhysicalDeviceRayQueryFeaturesKHR*>(s)->rayQuery;
    } else if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR) {
      accelerationStructure =
          reinterpret_cast<const VkPhysicalDeviceAccelerationStructureFeaturesKHR*>(s)
              ->accelerationStructure;
    }
  }
  Tracing tracing = tracingOf(options);
  bool hostEnabledRayQuery = rayQuery && accelerationStructure && bufferDeviceAddress_;
  if (tracing.mode == TracingMode::RayQuery && !hostEnabledRayQuery) {
    throw Error("ExternalDevice: " + tracing.label +
                "=ray-query, but the device was created without the rayQuery and "
                "accelerationStructure features (and bufferDeviceAddress)");
  }
  rayQuery_ = hostEnabledRayQuery && wantsRayQuery(tracing.mode, properties_);
  if (external.enabledFeatures && (!sync2 || !dynamicRendering)) {
    throw Error("ExternalDevice: the device was created without " +
                std::string(!sync2 ? "synchronization2" : "") +
                (!sync2 && !dynamicRendering ? " and " : "") +
                (!dynamicRendering ? "dynamicRendering" : "") +
                ", which guidegraph needs (enable DeviceFeatures(physicalDevice).chain() in "
                "VkDeviceCreateInfo::pNext)");
  }
  if (validation_) createMessenger();
  createCommandPool();
}

void Device::pickPhysicalDevice(const std::string& selection, const std::string& label) {
  uint32_t count = 0;
  vkEnumeratePhysicalDevices(instance_, &count, nullptr);
  std::vector<VkPhysicalDevice> devices(count);
  vkEnumeratePhysicalDevices(instance_, &count, devices.data());
  if (devices.empty()) {
    throw Error("no Vulkan device found (install mesa-vulkan-drivers for lavapipe)");
  }
  std::vector<VkPhysicalDeviceProperties> props(count);
  for (uint32_t i = 0; i < count; ++i) vkGetPhysicalDeviceProperties(devices[i], &props[i]);
  auto isCpu = [&](uint32_t i) { return props[i].deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU; };

  std::string list;
  for (uint32_t i = 0; i < count; ++i) {
    list += (i ? ", " : "") + std::to_string(i) + ": " + props[i].deviceName + " (" +
            deviceTypeName(props[i].deviceType) + ")";
  }

  int chosen = -1;
  if (selection == "auto" || selection == "gpu") {
    for (uint32_t i = 0; i < count && chosen < 0; ++i) {
      if (props[i].deviceType == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU) chosen = int(i);
    }
    for (uint32_t i = 0; i < count && chosen < 0; ++i) {
      if (!isCpu(i)) chosen = int(i);
    }
    if (chosen < 0 && selection == "gpu") {
      throw Error(label + "=gpu but only CPU devices are present: " + list);
    }
    for (uint32_t i = 0; i < count && chosen < 0; ++i) chosen = int(i);
  } else if (selection == "lavapipe" || selection == "cpu") {
    for (uint32_t i = 0; i < count && chosen < 0; ++i) {
      if (isCpu(i)) chosen = int(i);
    }
    if (chosen < 0) throw Error(label + "=" + selection + " but no CPU device: " + list);
  } else {
    char* end = nullptr;
    long index = std::strtol(selection.c_str(), &end, 10);
    if (end == selection.c_str() || *end != '\0' || index < 0 || index >= long(count)) {
      throw Error(label + " '" + selection +
                  "': expected auto, gpu, lavapipe or a device index; devices are " + list);
    }
    chosen = int(index);
  }
  physicalDevice_ = devices[size_t(chosen)];
}

Device::~Device() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    if (commandPool_) vkDestroyCommandPool(device_, commandPool_, nullptr);
    if (ownsHandles_) vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_ && ownsHandles_) vkDestroyInstance(instance_, nullptr);
}

uint32_t Device::findMemoryType(uint32_t typeBits, VkMemoryPropertyFlags flags) const {
  for (uint32_t i = 0; i < memoryProperties_.memoryTypeCount; ++i) {
    if ((typeBits & (1u << i)) &&
        (memoryProperties_.memoryTypes[i].propertyFlags & flags) == flags) {
      return i;
    }
  }
  throw Error("no Vulkan memory type with the requested properties");
}

void Device::checkAllocation(uint64_t bytes, uint32_t typeBits, VkMemoryPropertyFlags flags,
                             const std::string& what) const {
  auto mib = [](uint64_t b) { return std::to_string((b + (1u << 20) - 1) >> 20) + " MiB"; };
  if (bytes > maxAllocationBytes_)
    throw Error(what + " needs " + mib(bytes) + " in one allocation; " + name() +
                " allows at most " + mib(maxAllocationBytes_) + " (maxMemoryAllocationSize)");
  uint32_t type = findMemoryType(typeBits, flags);
  uint64_t heap = memoryProperties_.memoryHeaps[memoryProperties_.memoryTypes[type].heapIndex].size;
  if (bytes > heap)
    throw Error(what + " needs " + mib(bytes) + "; the memory heap of " + name() + " has " +
                mib(heap));
}

VkDeviceMemory Device::allocate(const VkMemoryRequirements& requirements,
                                VkMemoryPropertyFlags flags, bool deviceAddress) {
  checkAllocation(requirements.size, requirements.memoryTypeBits, flags, "an allocation");
  VkMemoryAllocateInfo info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  VkMemoryAllocateFlagsInfo addressFlags{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
  addressFlags.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
  if (deviceAddress) info.pNext = &addressFlags;
  info.allocationSize = requirements.size;
  info.memoryTypeIndex = findMemoryType(requirements.memoryTypeBits, flags);
  VkDeviceMemory memory = VK_NULL_HANDLE;
  vkCheck(vkAllocateMemory(device_, &info, nullptr, &memory), "vkAllocateMemory");
  return memory;
}

void Device::submitAndWait(const std::function<void(VkCommandBuffer)>& record) {
  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = commandPool_;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  vkCheck(vkAllocateCommandBuffers(device_, &alloc, &cmd), "vkAllocateCommandBuffers");
  VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkBeginCommandBuffer(cmd, &begin);
  try {
    record(cmd);
  } catch (...) {
    vkEndCommandBuffer(cmd);
    vkFreeCommandBuffers(device_, commandPool_, 1, &cmd);
    throw;
  }
  vkCheck(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
  VkFenceCreateInfo fenceInfo{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VkFence fence = VK_NULL_HANDLE;
  vkCheck(vkCreateFence(device_, &fenceInfo, nullptr, &fence), "vkCreateFence");
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd;
  VkResult result = vkQueueSubmit(queue_, 1, &submit, fence);
  if (result == VK_SUCCESS) result = vkWaitForFences(device_, 1, &fence, VK_TRUE, UINT64_MAX);
  vkDestroyFence(device_, fence, nullptr);
  vkFreeCommandBuffers(device_, commandPool_, 1, &cmd);
  vkCheck(result, "queue submit");
}

std::vector<ValidationMessage> Device::validationMessages() const {
  std::lock_guard lock(messagesMutex_);
  return messages_;
}

void Device::clearValidationMessages() {
  std::lock_guard lock(messagesMutex_);
  messages_.clear();
}

}  // namespace guidegraph
