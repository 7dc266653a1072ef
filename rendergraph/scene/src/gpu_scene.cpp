#include "guidegraph/gpu_scene.h"

#include <algorithm>
#include <cstring>

#include "acceleration_structure.h"
#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/sampling_tables.h"

namespace guidegraph {

namespace {

// Mirrors `Material` in passes/common/scene.glsl (std430, 208 bytes).
struct GpuMaterial {
  glm::vec4 baseColor;
  glm::vec4 emission;  // rgb radiance (factor x strength), a = alpha cutoff
  float metallic, roughness, specular, normalScale;
  glm::ivec4 textures;  // layers of baseColor, metallicRoughness, normal, emissive; -1 none
  glm::uvec4 flags;     // x: bit 0 double-sided, bit 1 alpha mask; y: sRGB base, z: sRGB emissive

  // --- KHR_texture_transform (bytes 80..175), one per texture slot in `textures` order ---
  glm::vec4 uvLinear[4];  // row-major 2x2: u' = x u + y v, v' = z u + w v (then the offset)
  glm::vec4 uvOffset[2];  // xy: slot 0 / 2, zw: slot 1 / 3 (uvOffset[slot / 2])
  // --- glass (KHR_materials_transmission / _ior / _volume), bytes 176..207 ---
  glm::vec4 absorption;  // rgb: Material::absorption() per metre, w: 0
  float transmission;
  float ior;                    // 0: Fresnel is 1 everywhere
  int32_t transmissionTexture;  // atlas layer (R channel), -1 none
  uint32_t glassPad;
};
static_assert(sizeof(GpuMaterial) == 208);

// Mirrors `PunctualLight` in scene.glsl.
struct GpuLight {
  glm::vec4 positionType;    // xyz, w = 0 point, 1 spot, 2 directional
  glm::vec4 directionRange;  // xyz direction the light shines in, w range (0 infinite)
  glm::vec4 intensity;       // rgb colour x intensity
  glm::vec4 cone;            // x cos outer, y cos inner
};

// Mirrors `EmissiveTriangle` in scene.glsl.
struct GpuEmissive {
  uint32_t triangle;
  float area;
  float pad0, pad1;
};

int32_t layerOf(const TextureRef& ref, const TextureAtlas& atlas) {
  return ref.texture < 0 ? -1 : int32_t(atlas.layerOfTexture[size_t(ref.texture)]);
}

void setSunInfo(GpuSceneInfo& info, const Sun& sun) {
  float cosHalf = std::cos(glm::radians(sun.angularDiameterDegrees) * 0.5f);
  info.sunDirection = glm::vec4(glm::normalize(sun.direction), cosHalf);
  info.sunRadiance = glm::vec4(sun.radiance, 2.0f * float(M_PI) * (1.0f - cosHalf));
}

}  // namespace

struct GpuScene::Allocation {
  Buffer buffer;
  Texture texture;
  VkDeviceMemory memory = VK_NULL_HANDLE;
};

GpuScene::GpuScene(Device& device, std::shared_ptr<const Scene> scene,
                   const GpuSceneOptions& options)
    : device_(device), scene_(std::move(scene)) {
  const Scene& s = *scene_;
  if (s.triangleCount() == 0) throw Error(s.sourcePath.string() + ": the scene has no triangles");
  features_ = detectFeatures(s);
  // With ray queries the driver builds its own structure: the BVH would be built for nothing.
  if (!device.usesRayQuery()) bvh_ = buildBvh(s);

  VkSamplerCreateInfo samplerInfo{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  samplerInfo.magFilter = VK_FILTER_LINEAR;
  samplerInfo.minFilter = VK_FILTER_LINEAR;
  samplerInfo.addressModeU = samplerInfo.addressModeV = samplerInfo.addressModeW =
      VK_SAMPLER_ADDRESS_MODE_REPEAT;
  vkCheck(vkCreateSampler(device.handle(), &samplerInfo, nullptr, &repeatSampler_), "sampler");
  // The environment wraps in longitude only; latitude clamps at the poles.
  samplerInfo.addressModeV = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
  vkCheck(vkCreateSampler(device.handle(), &samplerInfo, nullptr, &clampSampler_), "sampler");

  std::vector<glm::uvec4> triangles(s.triangleCount());
  for (size_t t = 0; t < triangles.size(); ++t) {
    triangles[t] = {s.indices[3 * t], s.indices[3 * t + 1], s.indices[3 * t + 2],
                    s.triangleMaterials[t]};
  }

  TextureAtlas atlas = packTextureAtlas(s.textures);
  std::vector<GpuMaterial> materials;
  for (const Material& m : s.materials) {
    GpuMaterial g{};
    g.baseColor = m.baseColorFactor;
    g.emission = glm::vec4(m.emission(), m.alphaCutoff);
    g.metallic = m.metallicFactor;
    g.roughness = m.roughnessFactor;
    g.specular = m.specularFactor;
    g.normalScale = m.normalScale;
    g.textures = {layerOf(m.baseColorTexture, atlas), layerOf(m.metallicRoughnessTexture, atlas),
                  layerOf(m.normalTexture, atlas), layerOf(m.emissiveTexture, atlas)};
    g.flags.x = (m.doubleSided ? 1u : 0u) | (m.alphaMode == AlphaMode::Mask ? 2u : 0u);
    auto srgb = [&](int32_t layer) {
      return layer >= 0 && atlas.srgbLayers[size_t(layer)] ? 1u : 0u;
    };
    g.flags.y = srgb(g.textures.x);
    g.flags.z = srgb(g.textures.w);
    const TextureRef* slots[4] = {&m.baseColorTexture, &m.metallicRoughnessTexture,
                                  &m.normalTexture, &m.emissiveTexture};
    for (int slot = 0; slot < 4; ++slot) {
      const TextureTransform& t = slots[slot]->transform;
      g.uvLinear[slot] = t.linearPart();
      glm::vec4& offset = g.uvOffset[slot / 2];
      if (slot % 2 == 0) {
        offset.x = t.offset.x;
        offset.y = t.offset.y;
      } else {
        offset.z = t.offset.x;
        offset.w = t.offset.y;
      }
    }
    g.absorption = glm::vec4(m.isTransmissive() ? m.absorption() : glm::vec3(0.0f), 0.0f);
    g.transmission = glm::clamp(m.transmissionFactor, 0.0f, 1.0f);
    g.ior = m.ior;
    g.transmissionTexture = layerOf(m.transmissionTexture, atlas);
    materials.push_back(g);
  }

  std::vector<GpuEmissive> emissive;
  std::vector<float> powers;
  for (const EmissiveTriangle& e : s.emissiveTriangles) {
    emissive.push_back({e.triangle, e.area, 0, 0});
    powers.push_back(e.power);
  }
  std::vector<AliasEntry> emissiveAlias = buildAliasTable(powers);
  std::vector<uint32_t> emissiveIndex(s.triangleCount(), ~0u);
  for (size_t i = 0; i < emissive.size(); ++i) emissiveIndex[emissive[i].triangle] = uint32_t(i);

  std::vector<GpuLight> lights;
  for (const PunctualLight& l : s.lights) {
    float type = l.type == LightType::Point ? 0.0f : l.type == LightType::Spot ? 1.0f : 2.0f;
    lights.push_back({glm::vec4(l.position, type), glm::vec4(glm::normalize(l.direction), l.range),
                      glm::vec4(l.color * l.intensity, 0.0f),
                      glm::vec4(std::cos(l.outerConeAngle), std::cos(l.innerConeAngle), 0, 0)});
  }

  GpuSceneInfo info{};
  if (s.sun) setSunInfo(info, *s.sun);
  glm::vec3 centre = s.bounds.center();
  info.sceneBounds = glm::vec4(centre, glm::length(s.bounds.diagonal()) * 0.5f);
  info.counts = {uint32_t(s.triangleCount()), uint32_t(emissive.size()), uint32_t(lights.size()),
                 atlas.layerCount};

  std::vector<float> envTexels(4, 0.0f);
  std::vector<AliasEntry> envAlias(1, AliasEntry{1.0f, 0, 1.0f, 0});
  uint32_t envWidth = 1, envHeight = 1;
  if (s.environment) {
    const EnvironmentMap& env = *s.environment;
    envWidth = env.width;
    envHeight = env.height;
    envTexels.assign(size_t(envWidth) * envHeight * 4, 1.0f);
    for (size_t i = 0; i < size_t(envWidth) * envHeight; ++i) {
      for (int c = 0; c < 3; ++c) envTexels[4 * i + size_t(c)] = env.rgb[3 * i + size_t(c)];
    }
    envAlias = buildEnvironmentDistribution(envWidth, envHeight, env.rgb).table;
    info.environmentParams = {env.intensity, glm::radians(env.rotationDegrees), float(envWidth),
                              float(envHeight)};
  }

  // Geometry too large for one storage-buffer descriptor is read by buffer address.
  uint64_t range = device.properties().limits.maxStorageBufferRange;
  size_t largest =
      std::max(s.vertices.size() * sizeof(Vertex), triangles.size() * sizeof(glm::uvec4));
  if (!device.usesRayQuery()) {  // with ray queries the BVH's arrays are not uploaded
    largest = std::max({largest, size_t(bvh_.nodeBytes()), size_t(bvh_.triangleBytes())});
  }
  useAddresses_ = options.forceBufferAddresses || largest > range;
  if (useAddresses_ && !device.supportsBufferDeviceAddress()) {
    throw Error(s.sourcePath.string() + ": the scene's geometry needs " +
                std::to_string(largest >> 20) + " MiB in one buffer; " + device.name() +
                " allows " + std::to_string(range >> 20) +
                " MiB per descriptor and has no bufferDeviceAddress");
  }
  Buffer& vertexBuffer =
      upload("vertices", s.vertices.data(), s.vertices.size() * sizeof(Vertex), useAddresses_);
  Buffer& triangleBuffer =
      upload("triangles", triangles.data(), triangles.size() * sizeof(glm::uvec4), useAddresses_);
  // With ray queries the driver's acceleration structures replace the BVH's buffers.
  Buffer* nodeBuffer = nullptr;
  Buffer* bvhTriangleBuffer = nullptr;
  if (device.usesRayQuery()) {
    std::vector<glm::vec3> positions(s.vertices.size());
    for (size_t i = 0; i < positions.size(); ++i) positions[i] = s.vertices[i].position;
    accelerationStructure_ = std::make_unique<SceneAccelerationStructure>(
        device, positions, s.indices, !features_.alphaMask);
  } else {
    nodeBuffer = &upload("bvhNodes", bvh_.compressedNodes.data(), bvh_.nodeBytes(), useAddresses_);
    bvhTriangleBuffer =
        &upload("bvhTriangles", bvh_.triangles.data(), bvh_.triangleBytes(), useAddresses_);
  }
  if (useAddresses_) {
    auto address = [&](const Buffer& b) {
      VkBufferDeviceAddressInfo addressInfo{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
      addressInfo.buffer = b.buffer;
      uint64_t a = vkGetBufferDeviceAddress(device.handle(), &addressInfo);
      return glm::uvec2(uint32_t(a), uint32_t(a >> 32));
    };
    glm::uvec2 v = address(vertexBuffer), t = address(triangleBuffer);
    info.addresses[0] = {v.x, v.y, t.x, t.y};
    if (nodeBuffer) {
      glm::uvec2 n = address(*nodeBuffer), b = address(*bvhTriangleBuffer);
      info.addresses[1] = {n.x, n.y, b.x, b.y};
    }
  }
  upload("sceneInfo", &info, sizeof info);
  upload("materials", materials.data(), materials.size() * sizeof(GpuMaterial));
  upload("emissiveTriangles", emissive.data(), emissive.size() * sizeof(GpuEmissive));
  upload("emissiveAlias", emissiveAlias.data(), emissiveAlias.size() * sizeof(AliasEntry));
  upload("emissiveIndex", emissiveIndex.data(), emissiveIndex.size() * sizeof(uint32_t));
  upload("lights", lights.data(), lights.size() * sizeof(GpuLight));
  upload("environmentAlias", envAlias.data(), envAlias.size() * sizeof(AliasEntry));
  uploadTexture("textureAtlas", Format::RGBA8Unorm, atlas.layerSize, atlas.layerSize,
                atlas.layerCount, atlas.texels.data(), atlas.texels.size(), repeatSampler_);
  uploadTexture("environmentMap", Format::RGBA32F, envWidth, envHeight, 1, envTexels.data(),
                envTexels.size() * sizeof(float), clampSampler_);
}

void GpuScene::setSun(const Sun& sun) {
  if (!scene_->sun) {
    throw Error(scene_->sourcePath.string() +
                ": setSun: the scene has no sun, so its shaders do not sample one");
  }
  GpuSceneInfo info{};
  setSunInfo(info, sun);
  Buffer* sceneInfo = buffer("sceneInfo");
  // The two vec4 at the start of SceneInfo; everything after them stays.
  device_.submitAndWait([&](VkCommandBuffer cmd) {
    transitionBuffer(cmd, *sceneInfo, transferDestination());
    vkCmdUpdateBuffer(cmd, sceneInfo->buffer, 0, 2 * sizeof(glm::vec4), &info);
    transitionBuffer(cmd, *sceneInfo, shaderReadAnyStage());
  });
}

GpuScene::~GpuScene() {
  VkDevice dev = device_.handle();
  vkDeviceWaitIdle(dev);
  accelerationStructure_.reset();
  for (auto& a : allocations_) {
    if (a->buffer.buffer) vkDestroyBuffer(dev, a->buffer.buffer, nullptr);
    if (a->texture.view) vkDestroyImageView(dev, a->texture.view, nullptr);
    if (a->texture.image) vkDestroyImage(dev, a->texture.image, nullptr);
    vkFreeMemory(dev, a->memory, nullptr);
  }
  vkDestroySampler(dev, repeatSampler_, nullptr);
  vkDestroySampler(dev, clampSampler_, nullptr);
}

ShaderDefines GpuScene::defines() const {
  ShaderDefines defines;
  if (useAddresses_) defines["SCENE_BUFFER_ADDRESSES"] = "1";
  if (accelerationStructure_) defines["SCENE_RAY_QUERY"] = "1";
  for (const auto& [name, value] : (forceAll_ ? SceneFeatures::forceAll() : features_).defines()) {
    defines[name] = value;
  }
  return defines;
}

Buffer& GpuScene::upload(const std::string& name, const void* data, size_t bytes,
                         bool deviceAddress) {
  // Descriptors cover at most maxStorageBufferRange (128 MiB on lavapipe); addressed buffers
  // only maxBufferSize. Say which buffer is too large rather than failing inside the driver.
  uint64_t limit =
      deviceAddress ? uint64_t(0xffffffffu) : device_.properties().limits.maxStorageBufferRange;
  if (bytes > limit) {
    throw Error(scene_->sourcePath.string() + ": scene buffer '" + name + "' needs " +
                std::to_string(bytes >> 20) + " MiB but this device allows " +
                std::to_string(limit >> 20) + " MiB per storage buffer");
  }
  // Empty lists still need a valid buffer to bind.
  static const uint8_t zeros[64] = {};
  if (bytes == 0) {
    data = zeros;
    bytes = sizeof zeros;
  }
  auto a = std::make_unique<Allocation>();
  a->buffer.name = "scene." + name;
  a->buffer.size = bytes;
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = bytes;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
               (deviceAddress ? VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT : 0);
  vkCheck(vkCreateBuffer(device_.handle(), &info, nullptr, &a->buffer.buffer), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device_.handle(), a->buffer.buffer, &req);
  a->memory = device_.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, deviceAddress);
  vkBindBufferMemory(device_.handle(), a->buffer.buffer, a->memory, 0);
  HostBuffer staging(device_, bytes, "staging");
  std::memcpy(staging.data(), data, bytes);
  device_.submitAndWait([&](VkCommandBuffer cmd) {
    VkBufferCopy region{0, 0, bytes};
    vkCmdCopyBuffer(cmd, staging.buffer().buffer, a->buffer.buffer, 1, &region);
    a->buffer.state = transferDestination();
    transitionBuffer(cmd, a->buffer, shaderReadAnyStage());
  });
  buffers_.push_back({name, &a->buffer});
  allocations_.push_back(std::move(a));
  return *buffers_.back().second;
}

Texture& GpuScene::uploadTexture(const std::string& name, Format format, uint32_t width,
                                 uint32_t height, uint32_t layers, const void* data, size_t bytes,
                                 VkSampler sampler) {
  auto a = std::make_unique<Allocation>();
  Texture& t = a->texture;
  t.name = "scene." + name;
  t.format = format;
  t.width = width;
  t.height = height;
  t.layers = layers;
  t.sampler = sampler;
  t.usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  info.imageType = VK_IMAGE_TYPE_2D;
  info.format = toVkFormat(format);
  info.extent = {width, height, 1};
  info.mipLevels = 1;
  info.arrayLayers = layers;
  info.samples = VK_SAMPLE_COUNT_1_BIT;
  info.tiling = VK_IMAGE_TILING_OPTIMAL;
  info.usage = t.usage;
  vkCheck(vkCreateImage(device_.handle(), &info, nullptr, &t.image), "vkCreateImage (scene)");
  VkMemoryRequirements req;
  vkGetImageMemoryRequirements(device_.handle(), t.image, &req);
  a->memory = device_.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  vkBindImageMemory(device_.handle(), t.image, a->memory, 0);
  VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
  view.image = t.image;
  // Shaders declare the atlas as sampler2DArray whatever its layer count.
  view.viewType = name == "textureAtlas" ? VK_IMAGE_VIEW_TYPE_2D_ARRAY : VK_IMAGE_VIEW_TYPE_2D;
  view.format = info.format;
  view.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, layers};
  vkCheck(vkCreateImageView(device_.handle(), &view, nullptr, &t.view),
          "vkCreateImageView (scene)");
  HostBuffer staging(device_, bytes, "staging");
  std::memcpy(staging.data(), data, bytes);
  device_.submitAndWait([&](VkCommandBuffer cmd) {
    transitionTexture(cmd, t, transferDestination(), true);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, layers};
    region.imageExtent = {width, height, 1};
    vkCmdCopyBufferToImage(cmd, staging.buffer().buffer, t.image,
                           VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    transitionTexture(cmd, t, shaderReadAnyStage());
  });
  textures_.push_back({name, &t});
  allocations_.push_back(std::move(a));
  return t;
}

double GpuScene::accelerationStructureBuildSeconds() const {
  return accelerationStructure_ ? accelerationStructure_->buildSeconds() : 0.0;
}

void GpuScene::bind(ShaderProgram& program) const {
  if (accelerationStructure_ && program.has("sceneAccel")) {
    program.set("sceneAccel", accelerationStructure_->topLevel());
  }
  for (const auto& [name, buffer] : buffers_) {
    if (program.has(name)) program.set(name, *buffer);
  }
  for (const auto& [name, texture] : textures_) {
    if (program.has(name)) program.set(name, *texture);
  }
}

Buffer* GpuScene::buffer(const std::string& name) {
  for (auto& [n, b] : buffers_) {
    if (n == name) return b;
  }
  return nullptr;
}

Texture* GpuScene::texture(const std::string& name) {
  for (auto& [n, t] : textures_) {
    if (n == name) return t;
  }
  return nullptr;
}

}  // namespace guidegraph
