// A host engine with its own Vulkan device, frame loop and raster G-buffer that drops
// guidegraph's path tracer into its pipeline (docs/embedding.md walks through it):
//
//   host-embed --scene samples/scenes/cornell-box.scene.json --graph graphs/pg.json \
//              --frames 16 --out out/host [--validate] [--check]
//
// Writes <out>.png (the host's colour target, written by the graph's tone mapper) and
// <out>.exr (the graph's HDR output trace.color). With --check it exits 2 if the image is
// black or holds NaN/Inf; with --validate, 1 on any validation message.
#include <vulkan/vulkan.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/gpu_scene.h"
#include "guidegraph/graph.h"
#include "guidegraph/image_io.h"
#include "guidegraph/registry.h"
#include "guidegraph/resource.h"
#include "guidegraph/scene.h"
#include "guidegraph/shader.h"

namespace {

void check(VkResult result, const char* what) {
  if (result != VK_SUCCESS)
    throw std::runtime_error(std::string(what) + " failed (" + std::to_string(result) + ")");
}

struct Options {
  std::string scene, graph, out = "host-embed";
  uint32_t width = 320, height = 180, frames = 16;
  bool validate = false, check = false;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--scene")
      o.scene = value();
    else if (a == "--graph")
      o.graph = value();
    else if (a == "--out")
      o.out = value();
    else if (a == "--width")
      o.width = uint32_t(std::stoul(value()));
    else if (a == "--height")
      o.height = uint32_t(std::stoul(value()));
    else if (a == "--frames")
      o.frames = uint32_t(std::stoul(value()));
    else if (a == "--validate")
      o.validate = true;
    else if (a == "--check")
      o.check = true;
    else
      throw std::runtime_error("unknown argument " + a);
  }
  if (o.scene.empty() || o.graph.empty())
    throw std::runtime_error(
        "usage: host-embed --scene S --graph G [--frames N] [--width W] [--height H] "
        "[--out PREFIX] [--validate] [--check]");
  return o;
}

std::vector<uint32_t> readSpirv(const std::string& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error(file + ": cannot open");
  std::vector<uint32_t> words(size_t(in.tellg()) / 4);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(words.data()), std::streamsize(words.size() * 4));
  return words;
}

// ---------------------------------------------------------------------------------------------
// The host's Vulkan: instance, device, queue. guidegraph adopts them.

struct HostVulkan {
  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t family = 0;
  std::unique_ptr<guidegraph::DeviceFeatures> features;
  VkPhysicalDeviceMemoryProperties memory{};

  explicit HostVulkan(bool validate) {
    std::vector<const char*> layers, extensions;
    if (validate) {
      layers.push_back("VK_LAYER_KHRONOS_validation");
      extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);  // guidegraph's messenger
    }
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "host-embed";
    app.apiVersion = VK_API_VERSION_1_3;
    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    info.pApplicationInfo = &app;
    info.enabledLayerCount = uint32_t(layers.size());
    info.ppEnabledLayerNames = layers.data();
    info.enabledExtensionCount = uint32_t(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    check(vkCreateInstance(&info, nullptr, &instance), "vkCreateInstance");

    uint32_t count = 0;
    vkEnumeratePhysicalDevices(instance, &count, nullptr);
    std::vector<VkPhysicalDevice> devices(count);
    vkEnumeratePhysicalDevices(instance, &count, devices.data());
    if (devices.empty()) throw std::runtime_error("no Vulkan device");
    // GUIDEGRAPH_DEVICE=lavapipe picks the CPU device, as guidegraph itself would.
    const char* env = std::getenv("GUIDEGRAPH_DEVICE");
    bool wantCpu = env && (std::string(env) == "lavapipe" || std::string(env) == "cpu");
    physical = devices[0];
    for (VkPhysicalDevice d : devices) {
      VkPhysicalDeviceProperties p;
      vkGetPhysicalDeviceProperties(d, &p);
      bool cpu = p.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
      if (cpu == wantCpu) {
        physical = d;
        break;
      }
    }
    vkGetPhysicalDeviceMemoryProperties(physical, &memory);

    vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, nullptr);
    std::vector<VkQueueFamilyProperties> families(count);
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, families.data());
    family = UINT32_MAX;
    for (uint32_t i = 0; i < count && family == UINT32_MAX; ++i) {
      VkQueueFlags need = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
      if ((families[i].queueFlags & need) == need) family = i;
    }
    if (family == UINT32_MAX) throw std::runtime_error("no graphics+compute queue");

    // What guidegraph needs and can use; a real engine would merge its own features in.
    features = std::make_unique<guidegraph::DeviceFeatures>(physical);
    if (!features->missing().empty())
      throw std::runtime_error("device lacks " + features->missing());
    float priority = 1.0f;
    VkDeviceQueueCreateInfo queueInfo{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    queueInfo.queueFamilyIndex = family;
    queueInfo.queueCount = 1;
    queueInfo.pQueuePriorities = &priority;
    VkDeviceCreateInfo deviceInfo{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    deviceInfo.pNext = features->chain();
    deviceInfo.queueCreateInfoCount = 1;
    deviceInfo.pQueueCreateInfos = &queueInfo;
    // Ray queries, where the device has them, need their extensions enabled too.
    deviceInfo.enabledExtensionCount = uint32_t(features->extensions().size());
    deviceInfo.ppEnabledExtensionNames = features->extensions().data();
    check(vkCreateDevice(physical, &deviceInfo, nullptr, &device), "vkCreateDevice");
    vkGetDeviceQueue(device, family, 0, &queue);
  }
  ~HostVulkan() {
    if (device) vkDestroyDevice(device, nullptr);
    if (instance) vkDestroyInstance(instance, nullptr);
  }

  uint32_t memoryType(uint32_t bits, VkMemoryPropertyFlags flags) const {
    for (uint32_t i = 0; i < memory.memoryTypeCount; ++i) {
      if ((bits & (1u << i)) && (memory.memoryTypes[i].propertyFlags & flags) == flags) return i;
    }
    throw std::runtime_error("no memory type");
  }
  VkDeviceMemory allocate(VkMemoryRequirements req, VkMemoryPropertyFlags flags) const {
    VkMemoryAllocateInfo info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    info.allocationSize = req.size;
    info.memoryTypeIndex = memoryType(req.memoryTypeBits, flags);
    VkDeviceMemory m;
    check(vkAllocateMemory(device, &info, nullptr, &m), "vkAllocateMemory");
    return m;
  }
};

struct HostImage {
  VkImage image = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkFormat format = VK_FORMAT_UNDEFINED;
  VkImageUsageFlags usage = 0;
};

HostImage createImage(const HostVulkan& vk, VkFormat format, uint32_t w, uint32_t h,
                      VkImageUsageFlags usage, VkImageAspectFlags aspect) {
  HostImage img;
  img.format = format;
  img.usage = usage;
  VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  info.imageType = VK_IMAGE_TYPE_2D;
  info.format = format;
  info.extent = {w, h, 1};
  info.mipLevels = 1;
  info.arrayLayers = 1;
  info.samples = VK_SAMPLE_COUNT_1_BIT;
  info.tiling = VK_IMAGE_TILING_OPTIMAL;
  info.usage = usage;
  check(vkCreateImage(vk.device, &info, nullptr, &img.image), "vkCreateImage");
  VkMemoryRequirements req;
  vkGetImageMemoryRequirements(vk.device, img.image, &req);
  img.memory = vk.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  vkBindImageMemory(vk.device, img.image, img.memory, 0);
  VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  view.image = img.image;
  view.viewType = VK_IMAGE_VIEW_TYPE_2D;
  view.format = format;
  view.subresourceRange = {aspect, 0, 1, 0, 1};
  check(vkCreateImageView(vk.device, &view, nullptr, &img.view), "vkCreateImageView");
  return img;
}

void destroy(const HostVulkan& vk, HostImage& img) {
  vkDestroyImageView(vk.device, img.view, nullptr);
  vkDestroyImage(vk.device, img.image, nullptr);
  vkFreeMemory(vk.device, img.memory, nullptr);
}

struct HostBufferMem {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  void* mapped = nullptr;
};

HostBufferMem createBuffer(const HostVulkan& vk, VkDeviceSize size, VkBufferUsageFlags usage) {
  HostBufferMem b;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = size;
  info.usage = usage;
  check(vkCreateBuffer(vk.device, &info, nullptr, &b.buffer), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(vk.device, b.buffer, &req);
  b.memory =
      vk.allocate(req, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
  vkBindBufferMemory(vk.device, b.buffer, b.memory, 0);
  check(vkMapMemory(vk.device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped), "vkMapMemory");
  return b;
}

void destroy(const HostVulkan& vk, HostBufferMem& b) {
  vkDestroyBuffer(vk.device, b.buffer, nullptr);
  vkFreeMemory(vk.device, b.memory, nullptr);
}

void imageBarrier(VkCommandBuffer cmd, VkImage image, VkImageAspectFlags aspect, VkImageLayout from,
                  VkImageLayout to, VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess,
                  VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess) {
  VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  b.srcStageMask = srcStage;
  b.srcAccessMask = srcAccess;
  b.dstStageMask = dstStage;
  b.dstAccessMask = dstAccess;
  b.oldLayout = from;
  b.newLayout = to;
  b.srcQueueFamilyIndex = b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.image = image;
  b.subresourceRange = {aspect, 0, 1, 0, 1};
  VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  dep.imageMemoryBarrierCount = 1;
  dep.pImageMemoryBarriers = &b;
  vkCmdPipelineBarrier2(cmd, &dep);
}

// ---------------------------------------------------------------------------------------------
// The host's G-buffer: eight colour targets and a depth buffer, one raster pipeline.

struct Target {
  const char* name;  // the import name guidegraph's graph reads
  VkFormat vkFormat;
  guidegraph::Format format;
};

constexpr std::array<Target, 8> kTargets = {{
    {"posW", VK_FORMAT_R32G32B32A32_SFLOAT, guidegraph::Format::RGBA32F},
    {"normW", VK_FORMAT_R32G32B32A32_SFLOAT, guidegraph::Format::RGBA32F},
    {"faceNormalW", VK_FORMAT_R32G32B32A32_SFLOAT, guidegraph::Format::RGBA32F},
    {"baseColor", VK_FORMAT_R16G16B16A16_SFLOAT, guidegraph::Format::RGBA16F},
    {"specRough", VK_FORMAT_R16G16B16A16_SFLOAT, guidegraph::Format::RGBA16F},
    {"emissive", VK_FORMAT_R16G16B16A16_SFLOAT, guidegraph::Format::RGBA16F},
    {"mvec", VK_FORMAT_R32G32_SFLOAT, guidegraph::Format::RG32F},
    {"linearZ", VK_FORMAT_R32G32_SFLOAT, guidegraph::Format::RG32F},
}};

struct HostVertex {
  float positionMetallic[4];
  float normalRoughness[4];
  float faceNormalSpecular[4];
  float baseColorDoubleSided[4];
  float emission[4];
};

struct CameraBlock {
  glm::mat4 viewProjection;
  glm::mat4 previousViewProjection;
  glm::vec4 position;
  glm::vec4 forward;
};

std::vector<HostVertex> flattenScene(const guidegraph::Scene& scene) {
  std::vector<HostVertex> out;
  out.reserve(scene.triangleCount() * 3);
  for (size_t t = 0; t < scene.triangleCount(); ++t) {
    glm::uvec3 tri = scene.triangle(t);
    const guidegraph::Material& m = scene.materials[scene.triangleMaterials[t]];
    glm::vec3 p0 = scene.vertices[tri.x].position, p1 = scene.vertices[tri.y].position,
              p2 = scene.vertices[tri.z].position;
    glm::vec3 ng = glm::cross(p1 - p0, p2 - p0);
    if (glm::dot(ng, ng) == 0.0f) continue;  // degenerate
    ng = glm::normalize(ng);
    glm::vec3 e = m.emission();
    for (uint32_t corner : {tri.x, tri.y, tri.z}) {
      const guidegraph::Vertex& v = scene.vertices[corner];
      out.push_back({{v.position.x, v.position.y, v.position.z, m.metallicFactor},
                     {v.normal.x, v.normal.y, v.normal.z, m.roughnessFactor},
                     {ng.x, ng.y, ng.z, m.specularFactor},
                     {m.baseColorFactor.r, m.baseColorFactor.g, m.baseColorFactor.b,
                      m.doubleSided ? 1.0f : 0.0f},
                     {e.r, e.g, e.b, 0.0f}});
    }
  }
  return out;
}

class HostGBuffer {
 public:
  HostGBuffer(const HostVulkan& vk, const guidegraph::Scene& scene, uint32_t w, uint32_t h,
              uint32_t framesInFlight)
      : vk_(vk), width_(w), height_(h) {
    for (const Target& t : kTargets) {
      images_.push_back(createImage(vk, t.vkFormat, w, h,
                                    VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT |
                                        VK_IMAGE_USAGE_STORAGE_BIT |
                                        VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                                    VK_IMAGE_ASPECT_COLOR_BIT));
    }
    depth_ = createImage(vk, VK_FORMAT_D32_SFLOAT, w, h,
                         VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, VK_IMAGE_ASPECT_DEPTH_BIT);
    std::vector<HostVertex> vertices = flattenScene(scene);
    vertexCount_ = uint32_t(vertices.size());
    vertices_ =
        createBuffer(vk, vertices.size() * sizeof(HostVertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    std::memcpy(vertices_.mapped, vertices.data(), vertices.size() * sizeof(HostVertex));
    for (uint32_t i = 0; i < framesInFlight; ++i) {
      cameras_.push_back(createBuffer(vk, sizeof(CameraBlock), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT));
    }
    createPipeline(framesInFlight);
  }

  ~HostGBuffer() {
    VkDevice d = vk_.device;
    vkDestroyPipeline(d, pipeline_, nullptr);
    vkDestroyPipelineLayout(d, layout_, nullptr);
    vkDestroyDescriptorPool(d, pool_, nullptr);
    vkDestroyDescriptorSetLayout(d, setLayout_, nullptr);
    for (auto& b : cameras_) destroy(vk_, b);
    destroy(vk_, vertices_);
    destroy(vk_, depth_);
    for (auto& i : images_) destroy(vk_, i);
  }

  const HostImage& image(size_t i) const { return images_[i]; }

  // Renders the scene into the targets. `first`: the targets are still UNDEFINED; later frames
  // find them where guidegraph's exit barrier left them: COLOR_ATTACHMENT_OPTIMAL.
  void render(VkCommandBuffer cmd, uint32_t slot, const CameraBlock& camera, bool first) {
    std::memcpy(cameras_[slot].mapped, &camera, sizeof camera);
    if (first) {
      for (const HostImage& img : images_) {
        imageBarrier(cmd, img.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                     VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_NONE, 0,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                     VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
      }
    }
    // Depth is the host's alone: drop last frame's.
    imageBarrier(
        cmd, depth_.image, VK_IMAGE_ASPECT_DEPTH_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
        VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL,
        VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
        VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
        VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
        VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT |
            VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT);
    std::vector<VkRenderingAttachmentInfo> colors;
    for (const HostImage& img : images_) {
      VkRenderingAttachmentInfo a{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
      a.imageView = img.view;
      a.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
      a.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;  // posW.w = 0: background
      a.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
      colors.push_back(a);
    }
    VkRenderingAttachmentInfo depth{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    depth.imageView = depth_.view;
    depth.imageLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL;
    depth.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    depth.storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    depth.clearValue.depthStencil = {0.0f, 0};  // reversed-Z: 0 is infinitely far
    VkRenderingInfo info{VK_STRUCTURE_TYPE_RENDERING_INFO};
    info.renderArea = {{0, 0}, {width_, height_}};
    info.layerCount = 1;
    info.colorAttachmentCount = uint32_t(colors.size());
    info.pColorAttachments = colors.data();
    info.pDepthAttachment = &depth;
    vkCmdBeginRendering(cmd, &info);
    // Flipped viewport: +Y up in NDC, row 0 at the top, as guidegraph's matrices expect.
    VkViewport viewport{0.0f, float(height_), float(width_), -float(height_), 0.0f, 1.0f};
    VkRect2D scissor{{0, 0}, {width_, height_}};
    vkCmdSetViewport(cmd, 0, 1, &viewport);
    vkCmdSetScissor(cmd, 0, 1, &scissor);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline_);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout_, 0, 1, &sets_[slot], 0,
                            nullptr);
    VkDeviceSize offset = 0;
    vkCmdBindVertexBuffers(cmd, 0, 1, &vertices_.buffer, &offset);
    vkCmdDraw(cmd, vertexCount_, 1, 0, 0);
    vkCmdEndRendering(cmd);
  }

 private:
  void createPipeline(uint32_t framesInFlight) {
    VkDevice d = vk_.device;
    VkDescriptorSetLayoutBinding binding{0, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1,
                                         VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT,
                                         nullptr};
    VkDescriptorSetLayoutCreateInfo setInfo{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    setInfo.bindingCount = 1;
    setInfo.pBindings = &binding;
    check(vkCreateDescriptorSetLayout(d, &setInfo, nullptr, &setLayout_), "set layout");
    VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, framesInFlight};
    VkDescriptorPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    poolInfo.maxSets = framesInFlight;
    poolInfo.poolSizeCount = 1;
    poolInfo.pPoolSizes = &size;
    check(vkCreateDescriptorPool(d, &poolInfo, nullptr, &pool_), "descriptor pool");
    sets_.resize(framesInFlight);
    std::vector<VkDescriptorSetLayout> layouts(framesInFlight, setLayout_);
    VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    alloc.descriptorPool = pool_;
    alloc.descriptorSetCount = framesInFlight;
    alloc.pSetLayouts = layouts.data();
    check(vkAllocateDescriptorSets(d, &alloc, sets_.data()), "descriptor sets");
    for (uint32_t i = 0; i < framesInFlight; ++i) {
      VkDescriptorBufferInfo buf{cameras_[i].buffer, 0, sizeof(CameraBlock)};
      VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      w.dstSet = sets_[i];
      w.descriptorCount = 1;
      w.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
      w.pBufferInfo = &buf;
      vkUpdateDescriptorSets(d, 1, &w, 0, nullptr);
    }
    VkPipelineLayoutCreateInfo layoutInfo{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    layoutInfo.setLayoutCount = 1;
    layoutInfo.pSetLayouts = &setLayout_;
    check(vkCreatePipelineLayout(d, &layoutInfo, nullptr, &layout_), "pipeline layout");

    VkShaderModule modules[2];
    const char* files[2] = {HOST_EMBED_SHADER_DIR "/gbuffer.vert.spv",
                            HOST_EMBED_SHADER_DIR "/gbuffer.frag.spv"};
    VkPipelineShaderStageCreateInfo stages[2];
    for (int i = 0; i < 2; ++i) {
      std::vector<uint32_t> code = readSpirv(files[i]);
      VkShaderModuleCreateInfo m{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
      m.codeSize = code.size() * 4;
      m.pCode = code.data();
      check(vkCreateShaderModule(d, &m, nullptr, &modules[i]), "shader module");
      stages[i] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
      stages[i].stage = i == 0 ? VK_SHADER_STAGE_VERTEX_BIT : VK_SHADER_STAGE_FRAGMENT_BIT;
      stages[i].module = modules[i];
      stages[i].pName = "main";
    }
    VkVertexInputBindingDescription vertexBinding{0, sizeof(HostVertex),
                                                  VK_VERTEX_INPUT_RATE_VERTEX};
    std::array<VkVertexInputAttributeDescription, 5> attributes;
    for (uint32_t i = 0; i < 5; ++i) {
      attributes[i] = {i, 0, VK_FORMAT_R32G32B32A32_SFLOAT, uint32_t(i * 16)};
    }
    VkPipelineVertexInputStateCreateInfo vertexInput{
        VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
    vertexInput.vertexBindingDescriptionCount = 1;
    vertexInput.pVertexBindingDescriptions = &vertexBinding;
    vertexInput.vertexAttributeDescriptionCount = uint32_t(attributes.size());
    vertexInput.pVertexAttributeDescriptions = attributes.data();
    VkPipelineInputAssemblyStateCreateInfo assembly{
        VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
    assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
    VkPipelineViewportStateCreateInfo viewport{
        VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
    viewport.viewportCount = 1;
    viewport.scissorCount = 1;
    VkPipelineRasterizationStateCreateInfo raster{
        VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
    raster.polygonMode = VK_POLYGON_MODE_FILL;
    raster.cullMode = VK_CULL_MODE_NONE;
    raster.lineWidth = 1.0f;
    VkPipelineMultisampleStateCreateInfo multisample{
        VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
    multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
    VkPipelineDepthStencilStateCreateInfo depth{
        VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
    depth.depthTestEnable = VK_TRUE;
    depth.depthWriteEnable = VK_TRUE;
    depth.depthCompareOp = VK_COMPARE_OP_GREATER;  // reversed-Z
    std::vector<VkPipelineColorBlendAttachmentState> blends(kTargets.size());
    for (auto& b : blends) {
      b = {};
      b.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT |
                         VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
    }
    VkPipelineColorBlendStateCreateInfo blend{
        VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
    blend.attachmentCount = uint32_t(blends.size());
    blend.pAttachments = blends.data();
    VkDynamicState dynamics[] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
    VkPipelineDynamicStateCreateInfo dynamic{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
    dynamic.dynamicStateCount = 2;
    dynamic.pDynamicStates = dynamics;
    std::vector<VkFormat> formats;
    for (const Target& t : kTargets) formats.push_back(t.vkFormat);
    VkPipelineRenderingCreateInfo rendering{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
    rendering.colorAttachmentCount = uint32_t(formats.size());
    rendering.pColorAttachmentFormats = formats.data();
    rendering.depthAttachmentFormat = VK_FORMAT_D32_SFLOAT;
    VkGraphicsPipelineCreateInfo info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
    info.pNext = &rendering;
    info.stageCount = 2;
    info.pStages = stages;
    info.pVertexInputState = &vertexInput;
    info.pInputAssemblyState = &assembly;
    info.pViewportState = &viewport;
    info.pRasterizationState = &raster;
    info.pMultisampleState = &multisample;
    info.pDepthStencilState = &depth;
    info.pColorBlendState = &blend;
    info.pDynamicState = &dynamic;
    info.layout = layout_;
    check(vkCreateGraphicsPipelines(d, VK_NULL_HANDLE, 1, &info, nullptr, &pipeline_),
          "vkCreateGraphicsPipelines");
    for (VkShaderModule m : modules) vkDestroyShaderModule(d, m, nullptr);
  }

  const HostVulkan& vk_;
  uint32_t width_, height_;
  std::vector<HostImage> images_;
  HostImage depth_;
  HostBufferMem vertices_;
  uint32_t vertexCount_ = 0;
  std::vector<HostBufferMem> cameras_;
  VkDescriptorSetLayout setLayout_ = VK_NULL_HANDLE;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorSet> sets_;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

CameraBlock cameraBlock(const guidegraph::Camera& camera, const guidegraph::Camera& previous,
                        float aspect) {
  CameraBlock c;
  c.viewProjection = guidegraph::viewProjectionMatrix(camera, aspect);
  c.previousViewProjection = guidegraph::viewProjectionMatrix(previous, aspect);
  c.position = glm::vec4(camera.position, 1.0f);
  c.forward = glm::vec4(camera.forward(), 0.0f);
  return c;
}

int run(const Options& o) {
  constexpr uint32_t kFramesInFlight = 2;
  HostVulkan vk(o.validate);

  // 1. guidegraph adopts the host's device; it destroys none of the host's handles.
  guidegraph::ExternalDevice external;
  external.instance = vk.instance;
  external.physicalDevice = vk.physical;
  external.device = vk.device;
  external.queue = vk.queue;
  external.queueFamily = vk.family;
  external.enabledFeatures = vk.features->chain();
  guidegraph::DeviceOptions deviceOptions;
  deviceOptions.validation = o.validate;
  deviceOptions.framesInFlight = kFramesInFlight;
  auto device = std::make_unique<guidegraph::Device>(external, deviceOptions);
  std::printf("host-embed: %s\n", device->name().c_str());

  {
    // 2. Passes come as plugins installed beside libguidegraph; shaders likewise.
    guidegraph::PassRegistry registry;
    registry.loadDefaultPlugins();
    auto shaders = guidegraph::ShaderLibrary::createDefault();
    auto scene = std::make_shared<guidegraph::Scene>(guidegraph::loadScene(o.scene));
    guidegraph::GpuScene gpuScene(*device, scene);

    // 3. The graph, with its G-buffer pass replaced by the host's targets and its tone mapper
    //    writing straight into the host's colour target.
    guidegraph::GraphDesc desc = guidegraph::GraphDesc::load(o.graph);
    std::vector<std::pair<std::string, guidegraph::Format>> ports;
    for (const Target& t : kTargets) ports.push_back({t.name, t.format});
    desc.replacePassWithImports("gbuffer", ports);
    desc.addImport({"color", guidegraph::ResourceKind::Texture, guidegraph::Format::RGBA8Unorm});
    desc.addEdge("tonemap.output", "imports.color");
    guidegraph::GraphOptions graphOptions;
    graphOptions.width = o.width;
    graphOptions.height = o.height;
    graphOptions.scene = &gpuScene;
    guidegraph::Graph graph(*device, registry, *shaders, desc, graphOptions);

    // 4. The host's resources and frame machinery.
    HostGBuffer gbuffer(vk, *scene, o.width, o.height, kFramesInFlight);
    HostImage color = createImage(vk, VK_FORMAT_R8G8B8A8_UNORM, o.width, o.height,
                                  VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                                  VK_IMAGE_ASPECT_COLOR_BIT);
    HostBufferMem readback =
        createBuffer(vk, uint64_t(o.width) * o.height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
    VkCommandPool pool;
    VkCommandPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    poolInfo.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    poolInfo.queueFamilyIndex = vk.family;
    check(vkCreateCommandPool(vk.device, &poolInfo, nullptr, &pool), "command pool");
    std::array<VkCommandBuffer, kFramesInFlight> cmds;
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = pool;
    alloc.commandBufferCount = kFramesInFlight;
    check(vkAllocateCommandBuffers(vk.device, &alloc, cmds.data()), "command buffers");
    std::array<VkFence, kFramesInFlight> fences;
    for (VkFence& f : fences) {
      VkFenceCreateInfo info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
      info.flags = VK_FENCE_CREATE_SIGNALED_BIT;
      check(vkCreateFence(vk.device, &info, nullptr, &f), "fence");
    }

    // The states the host promises on entry and wants back on exit.
    const guidegraph::ResourceState attachment{VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                                               VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                                               VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT};
    const guidegraph::ResourceState copySource{VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                               VK_PIPELINE_STAGE_2_COPY_BIT,
                                               VK_ACCESS_2_TRANSFER_READ_BIT};
    for (size_t i = 0; i < kTargets.size(); ++i) {
      guidegraph::ExternalTexture t;
      t.image = gbuffer.image(i).image;
      t.view = gbuffer.image(i).view;
      t.format = kTargets[i].format;
      t.width = o.width;
      t.height = o.height;
      t.usage = gbuffer.image(i).usage;
      t.entry = attachment;  // written by the host's raster pass just before
      t.exit = attachment;   // next frame's raster pass renders into it again
      graph.bindImport(kTargets[i].name, t);
    }
    guidegraph::ExternalTexture target;
    target.image = color.image;
    target.view = color.view;
    target.format = guidegraph::Format::RGBA8Unorm;
    target.width = o.width;
    target.height = o.height;
    target.usage = color.usage;
    target.entry = {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_NONE, VK_ACCESS_2_NONE};
    target.exit = copySource;  // the host copies it out after the frame
    graph.bindImport("color", target);

    // 5. The host's frame loop: no waits but the host's own fences.
    float aspect = float(o.width) / float(o.height);
    guidegraph::Camera previous = scene->cameraAt(0.0f);
    for (uint32_t frame = 0; frame < o.frames; ++frame) {
      uint32_t slot = frame % kFramesInFlight;
      check(vkWaitForFences(vk.device, 1, &fences[slot], VK_TRUE, UINT64_MAX), "wait");
      check(vkResetFences(vk.device, 1, &fences[slot]), "reset fence");
      VkCommandBuffer cmd = cmds[slot];
      vkResetCommandBuffer(cmd, 0);
      VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
      begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
      vkBeginCommandBuffer(cmd, &begin);

      guidegraph::Camera camera = scene->cameraAt(float(frame) / 30.0f);
      gbuffer.render(cmd, slot, cameraBlock(camera, previous, aspect), frame == 0);
      previous = camera;
      if (frame == 1) {
        // From now on the colour target enters in the state the last frame's exit left it.
        target.entry = copySource;
        graph.bindImport("color", target);
      }
      graph.setCamera(camera);
      graph.record(cmd);  // guidegraph's commands, between the host's

      if (frame + 1 == o.frames) {
        VkBufferImageCopy region{};
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {o.width, o.height, 1};
        vkCmdCopyImageToBuffer(cmd, color.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                               readback.buffer, 1, &region);
      }
      check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
      VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
      submit.commandBufferCount = 1;
      submit.pCommandBuffers = &cmd;
      check(vkQueueSubmit(vk.queue, 1, &submit, fences[slot]), "vkQueueSubmit");
    }
    vkDeviceWaitIdle(vk.device);

    // 6. Results: the host's colour target (PNG) and the graph's HDR output (EXR).
    guidegraph::Image png;
    png.width = o.width;
    png.height = o.height;
    png.channels = 4;
    const uint8_t* bytes = static_cast<const uint8_t*>(readback.mapped);
    png.pixels.resize(size_t(o.width) * o.height * 4);
    for (size_t i = 0; i < png.pixels.size(); ++i) png.pixels[i] = float(bytes[i]) / 255.0f;
    guidegraph::saveImage(o.out + ".png", png);
    std::vector<float> hdr = guidegraph::readTexture(*device, graph.texture("trace.color"));
    guidegraph::saveTexture(*device, graph.texture("trace.color"), o.out + ".exr");

    double sum = 0.0, hdrSum = 0.0;
    size_t bad = 0;
    for (size_t i = 0; i < png.pixels.size(); i += 4) {
      sum += png.pixels[i] + png.pixels[i + 1] + png.pixels[i + 2];
    }
    for (size_t i = 0; i < hdr.size(); i += 4) {
      for (int c = 0; c < 3; ++c) {
        if (!std::isfinite(hdr[i + size_t(c)]))
          ++bad;
        else
          hdrSum += hdr[i + size_t(c)];
      }
    }
    double mean = sum / (3.0 * o.width * o.height);
    std::printf(
        "host-embed: %u frames at %ux%u, mean display value %.4f, mean radiance %.4f, "
        "%zu non-finite values; wrote %s.png and %s.exr\n",
        o.frames, o.width, o.height, mean, hdrSum / (3.0 * o.width * o.height), bad, o.out.c_str(),
        o.out.c_str());
    for (const auto& t : graph.lastTimings())
      std::printf("  %-10s %8.3f ms\n", t.pass.c_str(), t.ms);

    for (VkFence f : fences) vkDestroyFence(vk.device, f, nullptr);
    vkDestroyCommandPool(vk.device, pool, nullptr);
    destroy(vk, readback);
    destroy(vk, color);
    if (o.check && (bad > 0 || mean < 1e-3)) {
      std::fprintf(stderr, "host-embed: the image is %s\n", bad ? "not finite" : "black");
      return 2;
    }
  }
  auto messages = device->validationMessages();
  device.reset();  // guidegraph lets go; the host's device and instance are still alive
  for (const auto& m : messages)
    std::fprintf(stderr, "validation %s: %s\n", m.severity.c_str(), m.text.c_str());
  return messages.empty() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "host-embed: %s\n", e.what());
    return 1;
  }
}
