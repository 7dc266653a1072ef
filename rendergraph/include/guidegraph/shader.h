// GLSL compiled at run time by glslang, cached as SPIR-V, reflected with SPIRV-Cross so
// descriptor layouts and push constants are never written twice by hand.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "guidegraph/format.h"
#include "guidegraph/params.h"

namespace guidegraph {

class Device;
class Texture;
class Buffer;

// Preprocessor defines, sorted so equal sets hash equally.
using ShaderDefines = std::map<std::string, std::string>;

enum class ShaderStage { Compute, Vertex, Fragment };

struct ShaderBinding {
  std::string name;
  uint32_t set = 0;
  uint32_t binding = 0;
  VkDescriptorType type = VK_DESCRIPTOR_TYPE_MAX_ENUM;
  Format imageFormat = Format::Unknown;  // for storage images: the declared layout format
  bool writable = false;                 // storage images and buffers not declared readonly
};

// A scalar or vector member of the push-constant block.
struct PushConstantMember {
  enum class Kind { Float, Int, Uint };
  std::string name;
  uint32_t offset = 0;
  Kind kind = Kind::Float;
  uint32_t components = 1;
};

struct ShaderReflection {
  std::vector<ShaderBinding> bindings;
  uint32_t pushConstantSize = 0;
  std::vector<PushConstantMember> pushConstants;  // in declaration order
  uint32_t workgroupSize[3] = {1, 1, 1};
};

struct CompiledShader {
  std::vector<uint32_t> spirv;
  ShaderReflection reflection;
  bool fromCache = false;
};

class ShaderLibrary {
 public:
  // `searchPaths` are roots for shader names and #include "..." lookups, tried in order.
  // `cacheDir` holds SPIR-V keyed by the hash of the preprocessed source and defines; empty
  // disables the cache.
  ShaderLibrary(std::vector<std::filesystem::path> searchPaths, std::filesystem::path cacheDir);
  ~ShaderLibrary();

  // The default roots: $GUIDEGRAPH_SHADER_PATH (colon separated), the source tree's passes/
  // and the installed share folder; the cache under $XDG_CACHE_HOME or ~/.cache.
  static std::unique_ptr<ShaderLibrary> createDefault();

  // Compiles `name` (relative to a search path, e.g. "ToneMap/ToneMap.comp"). Errors throw
  // guidegraph::Error as "file:line: message" lines.
  CompiledShader compile(const std::string& name, ShaderStage stage,
                         const ShaderDefines& defines = {});
  // Compiles source text held in memory; `virtualName` is used in messages and includes are
  // resolved against the search paths.
  CompiledShader compileSource(const std::string& source, const std::string& virtualName,
                               ShaderStage stage, const ShaderDefines& defines = {});

  std::filesystem::path resolve(const std::string& name) const;
  const std::vector<std::filesystem::path>& searchPaths() const { return searchPaths_; }
  uint64_t cacheHits() const { return cacheHits_; }
  uint64_t compiles() const { return compiles_; }

 private:
  std::vector<std::filesystem::path> searchPaths_;
  std::filesystem::path cacheDir_;
  uint64_t cacheHits_ = 0;
  uint64_t compiles_ = 0;
};

// Reflects SPIR-V (exposed for tests and for graphics pipelines built by passes).
ShaderReflection reflectSpirv(const std::vector<uint32_t>& spirv, const std::string& name);

// A pipeline whose descriptor bindings are set by shader variable name:
//   program.set("input", texture); program.setConstants(params); then dispatch or draw.
// Bound resources get the barriers their declared access (readonly / writeonly) needs before
// each dispatch or draw. Descriptor sets come from pools recycled at Device::beginFrame(), one
// set of pools per frame in flight.
class ShaderProgram {
 public:
  virtual ~ShaderProgram();
  ShaderProgram(const ShaderProgram&) = delete;
  ShaderProgram& operator=(const ShaderProgram&) = delete;

  void set(const std::string& name, Texture& texture);
  void set(const std::string& name, Buffer& buffer);
  // A top-level acceleration structure (accelerationStructureEXT), built before the frame.
  void set(const std::string& name, VkAccelerationStructureKHR accelerationStructure);
  template <typename T>
  void setConstants(const T& constants) {
    setConstantBytes(&constants, sizeof(T));
  }
  void setConstantBytes(const void* data, uint32_t size);
  // Push constants by member name, so that no pass writes the GLSL block again as a C++
  // struct: every member named like a parameter of `params` takes its value (bool: 0 or 1,
  // choice: the index of the choice in its schema, int, float), converted to the member's
  // type. Members no parameter names are left as they are, for setConstant.
  void setConstants(const Params& params);
  // One member by name; throws naming the shader when it has no such member, or when the
  // value does not fit it (a negative value for a uint, a fraction for an integer).
  void setConstant(const std::string& member, double value);
  // A vector member (vec2, uvec3, ...): one value per component.
  void setConstant(const std::string& member, std::initializer_list<double> components);
  bool hasConstant(const std::string& member) const;
  // Whether the shader declares a descriptor of this name (optional bindings, e.g. scene).
  bool has(const std::string& name) const;

  const ShaderReflection& reflection() const { return reflection_; }
  const std::string& name() const { return name_; }

 protected:
  ShaderProgram(Device& device, std::string name, VkPipelineBindPoint bindPoint,
                VkShaderStageFlags stages, VkPipelineStageFlags2 pipelineStages);
  // Builds the set layout and pipeline layout from reflection_ (filled by the subclass).
  void createLayouts();
  // Barriers for every bound resource; call outside a rendering scope.
  void prepareResources(VkCommandBuffer cmd);
  // Allocates and writes this draw's descriptor set, binds it, the pipeline and constants.
  void bindState(VkCommandBuffer cmd);
  VkShaderModule createModule(const std::vector<uint32_t>& spirv);

  Device& device_;
  std::string name_;
  ShaderReflection reflection_;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  std::vector<VkShaderModule> modules_;

 private:
  struct Bound;
  VkPipelineBindPoint bindPoint_;
  VkShaderStageFlags stages_;
  VkPipelineStageFlags2 pipelineStages_;
  VkDescriptorSetLayout setLayout_ = VK_NULL_HANDLE;
  VkSampler sampler_ = VK_NULL_HANDLE;
  // One set of descriptor pools per frame in flight (Device::framesInFlight()): a frame's
  // pools are reset when frame N + framesInFlight first uses the program.
  struct PoolSet {
    std::vector<VkDescriptorPool> pools;
    size_t current = 0;
    uint64_t frame = ~0ull;
  };
  std::vector<PoolSet> poolSets_;
  std::vector<uint8_t> constants_;
  std::vector<std::unique_ptr<Bound>> bound_;
  void growPool(PoolSet& set);
  VkSampler sampler();
  size_t indexOf(const std::string& name, VkDescriptorType a, VkDescriptorType b) const;
  const PushConstantMember* findConstant(const std::string& member) const;
};

class ComputeProgram : public ShaderProgram {
 public:
  ComputeProgram(Device& device, ShaderLibrary& library, const std::string& name,
                 const ShaderDefines& defines = {});

  // Dispatches enough workgroups to cover `threadsX` x `threadsY` x `threadsZ` threads.
  void dispatch(VkCommandBuffer cmd, uint32_t threadsX, uint32_t threadsY = 1,
                uint32_t threadsZ = 1);
};

struct GraphicsProgramDesc {
  std::string vertexShader;
  std::string fragmentShader;
  ShaderDefines defines;
  std::vector<Format> colorFormats;
  Format depthFormat = Format::Unknown;  // Unknown: no depth attachment
  VkCullModeFlags cullMode = VK_CULL_MODE_NONE;
};

// A raster pipeline drawing with dynamic rendering. Vertices are pulled from storage buffers
// in the vertex shader (gl_VertexIndex), so there is no vertex input state.
class GraphicsProgram : public ShaderProgram {
 public:
  GraphicsProgram(Device& device, ShaderLibrary& library, const GraphicsProgramDesc& desc);

  // Clears the attachments (colours to `clearColor`, depth to 0: reversed-Z, see graph.h), draws
  // `vertexCount` vertices and ends rendering. The textures must be in attachment layouts already.
  void draw(VkCommandBuffer cmd, const std::vector<Texture*>& colors, Texture* depth,
            uint32_t vertexCount, const float clearColor[4]);

 private:
  GraphicsProgramDesc desc_;
};

}  // namespace guidegraph
