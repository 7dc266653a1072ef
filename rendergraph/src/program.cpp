#include <spirv_cross/spirv_cross_c.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/resource.h"
#include "guidegraph/shader.h"

namespace guidegraph {
namespace {

Format fromSpvFormat(SpvImageFormat format) {
  switch (format) {
    case SpvImageFormatRgba32f:
      return Format::RGBA32F;
    case SpvImageFormatRgba16f:
      return Format::RGBA16F;
    case SpvImageFormatRg32f:
      return Format::RG32F;
    case SpvImageFormatRg16f:
      return Format::RG16F;
    case SpvImageFormatR32f:
      return Format::R32F;
    case SpvImageFormatR16f:
      return Format::R16F;
    case SpvImageFormatRgba8:
      return Format::RGBA8Unorm;
    case SpvImageFormatR32ui:
      return Format::R32Uint;
    case SpvImageFormatRg32ui:
      return Format::RG32Uint;
    case SpvImageFormatRgba32ui:
      return Format::RGBA32Uint;
    default:
      return Format::Unknown;
  }
}

struct SpvcContext {
  spvc_context context = nullptr;
  SpvcContext() { spvc_context_create(&context); }
  ~SpvcContext() { spvc_context_destroy(context); }
};

}  // namespace

namespace {

std::vector<PushConstantMember> reflectPushConstants(spvc_compiler compiler, spvc_type_id blockId) {
  std::vector<PushConstantMember> members;
  spvc_type block = spvc_compiler_get_type_handle(compiler, blockId);
  for (unsigned i = 0; i < spvc_type_get_num_member_types(block); ++i) {
    spvc_type member = spvc_compiler_get_type_handle(compiler, spvc_type_get_member_type(block, i));
    PushConstantMember m;
    m.name = spvc_compiler_get_member_name(compiler, blockId, i);
    unsigned offset = 0;
    spvc_compiler_type_struct_member_offset(compiler, block, i, &offset);
    m.offset = offset;
    m.components = spvc_type_get_vector_size(member);
    bool scalarOrVector =
        spvc_type_get_columns(member) == 1 && spvc_type_get_num_array_dimensions(member) == 0;
    switch (spvc_type_get_basetype(member)) {
      case SPVC_BASETYPE_FP32:
        m.kind = PushConstantMember::Kind::Float;
        break;
      case SPVC_BASETYPE_INT32:
        m.kind = PushConstantMember::Kind::Int;
        break;
      case SPVC_BASETYPE_UINT32:
        m.kind = PushConstantMember::Kind::Uint;
        break;
      default:
        scalarOrVector = false;
    }
    // Other members (matrices, arrays, structs) are written as bytes by their pass.
    if (scalarOrVector) members.push_back(m);
  }
  return members;
}

}  // namespace

ShaderReflection reflectSpirv(const std::vector<uint32_t>& spirv, const std::string& name) {
  SpvcContext ctx;
  spvc_parsed_ir ir = nullptr;
  spvc_compiler compiler = nullptr;
  if (spvc_context_parse_spirv(ctx.context, spirv.data(), spirv.size(), &ir) != SPVC_SUCCESS ||
      spvc_context_create_compiler(ctx.context, SPVC_BACKEND_NONE, ir,
                                   SPVC_CAPTURE_MODE_TAKE_OWNERSHIP, &compiler) != SPVC_SUCCESS) {
    throw Error(name +
                ": SPIR-V reflection failed: " + spvc_context_get_last_error_string(ctx.context));
  }
  spvc_resources resources = nullptr;
  spvc_compiler_create_shader_resources(compiler, &resources);

  ShaderReflection reflection;
  struct Kind {
    spvc_resource_type spvc;
    VkDescriptorType vk;
  };
  const Kind kinds[] = {
      {SPVC_RESOURCE_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER},
      {SPVC_RESOURCE_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
      {SPVC_RESOURCE_TYPE_STORAGE_IMAGE, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE},
      {SPVC_RESOURCE_TYPE_SAMPLED_IMAGE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
      {SPVC_RESOURCE_TYPE_ACCELERATION_STRUCTURE, VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR},
  };
  for (const Kind& kind : kinds) {
    const spvc_reflected_resource* list = nullptr;
    size_t count = 0;
    spvc_resources_get_resource_list_for_type(resources, kind.spvc, &list, &count);
    for (size_t i = 0; i < count; ++i) {
      ShaderBinding binding;
      // Bind buffers by instance name when there is one ("nodes" in `buffer Nodes {} nodes;`).
      const char* instance = spvc_compiler_get_name(compiler, list[i].id);
      binding.name = instance && *instance ? instance : list[i].name;
      binding.set = spvc_compiler_get_decoration(compiler, list[i].id, SpvDecorationDescriptorSet);
      binding.binding = spvc_compiler_get_decoration(compiler, list[i].id, SpvDecorationBinding);
      binding.type = kind.vk;
      spvc_type type = spvc_compiler_get_type_handle(compiler, list[i].type_id);
      if (spvc_type_get_num_array_dimensions(type) > 0) {
        throw Error(name + ": descriptor '" + binding.name +
                    "' is an array; guidegraph binds single resources (no descriptor indexing)");
      }
      if (kind.vk == VK_DESCRIPTOR_TYPE_STORAGE_IMAGE) {
        binding.imageFormat = fromSpvFormat(spvc_type_get_image_storage_format(type));
        binding.writable =
            !spvc_compiler_has_decoration(compiler, list[i].id, SpvDecorationNonWritable);
      } else if (kind.vk == VK_DESCRIPTOR_TYPE_STORAGE_BUFFER) {
        binding.writable = !spvc_compiler_get_member_decoration(compiler, list[i].base_type_id, 0,
                                                                SpvDecorationNonWritable);
      }
      if (binding.set != 0) {
        throw Error(name + ": descriptor '" + binding.name + "' uses set " +
                    std::to_string(binding.set) + "; guidegraph shaders use set 0 only");
      }
      reflection.bindings.push_back(binding);
    }
  }
  std::sort(reflection.bindings.begin(), reflection.bindings.end(),
            [](const ShaderBinding& a, const ShaderBinding& b) { return a.binding < b.binding; });
  for (size_t i = 1; i < reflection.bindings.size(); ++i) {
    if (reflection.bindings[i].binding == reflection.bindings[i - 1].binding) {
      throw Error(name + ": descriptors '" + reflection.bindings[i - 1].name + "' and '" +
                  reflection.bindings[i].name + "' share binding " +
                  std::to_string(reflection.bindings[i].binding));
    }
  }

  const spvc_reflected_resource* push = nullptr;
  size_t pushCount = 0;
  spvc_resources_get_resource_list_for_type(resources, SPVC_RESOURCE_TYPE_PUSH_CONSTANT, &push,
                                            &pushCount);
  if (pushCount > 0) {
    size_t size = 0;
    spvc_compiler_get_declared_struct_size(
        compiler, spvc_compiler_get_type_handle(compiler, push[0].base_type_id), &size);
    reflection.pushConstantSize = uint32_t(size);
    reflection.pushConstants = reflectPushConstants(compiler, push[0].base_type_id);
  }
  for (uint32_t axis = 0; axis < 3; ++axis) {
    reflection.workgroupSize[axis] =
        std::max(1u, spvc_compiler_get_execution_mode_argument_by_index(
                         compiler, SpvExecutionModeLocalSize, axis));
  }
  return reflection;
}

struct ShaderProgram::Bound {
  Texture* texture = nullptr;
  Buffer* buffer = nullptr;
  VkAccelerationStructureKHR accelerationStructure = VK_NULL_HANDLE;
};

ShaderProgram::ShaderProgram(Device& device, std::string name, VkPipelineBindPoint bindPoint,
                             VkShaderStageFlags stages, VkPipelineStageFlags2 pipelineStages)
    : device_(device),
      name_(std::move(name)),
      bindPoint_(bindPoint),
      stages_(stages),
      pipelineStages_(pipelineStages) {}

ShaderProgram::~ShaderProgram() {
  VkDevice dev = device_.handle();
  for (PoolSet& set : poolSets_) {
    for (VkDescriptorPool pool : set.pools) vkDestroyDescriptorPool(dev, pool, nullptr);
  }
  if (sampler_) vkDestroySampler(dev, sampler_, nullptr);
  if (pipeline_) vkDestroyPipeline(dev, pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(dev, layout_, nullptr);
  if (setLayout_) vkDestroyDescriptorSetLayout(dev, setLayout_, nullptr);
  for (VkShaderModule module : modules_) vkDestroyShaderModule(dev, module, nullptr);
}

VkShaderModule ShaderProgram::createModule(const std::vector<uint32_t>& spirv) {
  VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  info.codeSize = spirv.size() * 4;
  info.pCode = spirv.data();
  VkShaderModule module = VK_NULL_HANDLE;
  vkCheck(vkCreateShaderModule(device_.handle(), &info, nullptr, &module), "vkCreateShaderModule");
  modules_.push_back(module);
  return module;
}

void ShaderProgram::createLayouts() {
  VkDevice dev = device_.handle();
  std::vector<VkDescriptorSetLayoutBinding> layoutBindings;
  for (const ShaderBinding& b : reflection_.bindings) {
    layoutBindings.push_back({b.binding, b.type, 1, stages_, nullptr});
  }
  VkDescriptorSetLayoutCreateInfo setInfo{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  setInfo.bindingCount = uint32_t(layoutBindings.size());
  setInfo.pBindings = layoutBindings.data();
  vkCheck(vkCreateDescriptorSetLayout(dev, &setInfo, nullptr, &setLayout_), "descriptor layout");

  VkPushConstantRange range{stages_, 0, reflection_.pushConstantSize};
  VkPipelineLayoutCreateInfo layoutInfo{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layoutInfo.setLayoutCount = 1;
  layoutInfo.pSetLayouts = &setLayout_;
  layoutInfo.pushConstantRangeCount = reflection_.pushConstantSize ? 1 : 0;
  layoutInfo.pPushConstantRanges = &range;
  vkCheck(vkCreatePipelineLayout(dev, &layoutInfo, nullptr, &layout_), "pipeline layout");

  bound_.resize(reflection_.bindings.size());
  for (auto& b : bound_) b = std::make_unique<Bound>();
  constants_.assign(reflection_.pushConstantSize, 0);
}

bool ShaderProgram::has(const std::string& name) const {
  return std::any_of(reflection_.bindings.begin(), reflection_.bindings.end(),
                     [&](const ShaderBinding& b) { return b.name == name; });
}

size_t ShaderProgram::indexOf(const std::string& name, VkDescriptorType a,
                              VkDescriptorType b) const {
  for (size_t i = 0; i < reflection_.bindings.size(); ++i) {
    const ShaderBinding& binding = reflection_.bindings[i];
    if (binding.name != name) continue;
    if (binding.type != a && binding.type != b) {
      throw Error(name_ + ": '" + name + "' is bound as the wrong kind of resource");
    }
    return i;
  }
  std::string known;
  for (const ShaderBinding& binding : reflection_.bindings) {
    known += (known.empty() ? "" : ", ") + binding.name;
  }
  throw Error(name_ + ": no descriptor named '" + name +
              "' (the shader declares: " + (known.empty() ? "none" : known) + ")");
}

void ShaderProgram::set(const std::string& name, Texture& texture) {
  size_t i =
      indexOf(name, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER);
  const ShaderBinding& binding = reflection_.bindings[i];
  if (binding.type == VK_DESCRIPTOR_TYPE_STORAGE_IMAGE && binding.imageFormat != Format::Unknown &&
      binding.imageFormat != texture.format) {
    throw Error(name_ + ": image '" + name + "' is declared " +
                std::string(formatName(binding.imageFormat)) + " but texture '" + texture.name +
                "' is " + std::string(formatName(texture.format)));
  }
  bound_[i]->texture = &texture;
  bound_[i]->buffer = nullptr;
}

void ShaderProgram::set(const std::string& name, Buffer& buffer) {
  size_t i = indexOf(name, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER);
  bound_[i]->buffer = &buffer;
  bound_[i]->texture = nullptr;
}

void ShaderProgram::set(const std::string& name, VkAccelerationStructureKHR accelerationStructure) {
  size_t i = indexOf(name, VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR,
                     VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR);
  bound_[i]->accelerationStructure = accelerationStructure;
}

void ShaderProgram::setConstantBytes(const void* data, uint32_t size) {
  if (size != reflection_.pushConstantSize) {
    throw Error(name_ + ": push constants are " + std::to_string(reflection_.pushConstantSize) +
                " bytes in the shader but " + std::to_string(size) + " on the host");
  }
  std::memcpy(constants_.data(), data, size);
}

void ShaderProgram::setConstant(const std::string& member, double value) {
  setConstant(member, {value});
}

const PushConstantMember* ShaderProgram::findConstant(const std::string& member) const {
  for (const PushConstantMember& m : reflection_.pushConstants)
    if (m.name == member) return &m;
  return nullptr;
}

bool ShaderProgram::hasConstant(const std::string& member) const {
  return findConstant(member) != nullptr;
}

void ShaderProgram::setConstant(const std::string& member,
                                std::initializer_list<double> components) {
  const PushConstantMember* constant = findConstant(member);
  if (!constant) throw Error(name_ + ": no push constant named '" + member + "'");
  if (components.size() != constant->components)
    throw Error(name_ + ": push constant '" + member + "' has " +
                std::to_string(constant->components) + " components; " +
                std::to_string(components.size()) + " given");
  uint8_t* at = constants_.data() + constant->offset;
  for (double value : components) {
    if (constant->kind == PushConstantMember::Kind::Float) {
      float f = float(value);
      std::memcpy(at, &f, 4);
    } else {
      bool isUint = constant->kind == PushConstantMember::Kind::Uint;
      double lowest = isUint ? 0.0 : -2147483648.0;
      double highest = isUint ? 4294967295.0 : 2147483647.0;
      if (value != std::floor(value) || value < lowest || value > highest)
        throw Error(name_ + ": push constant '" + member + "' is " +
                    (isUint ? "a uint" : "an int") + "; " + std::to_string(value) +
                    " does not fit it");
      uint32_t bits = isUint ? uint32_t(value) : uint32_t(int32_t(value));
      std::memcpy(at, &bits, 4);
    }
    at += 4;
  }
}

void ShaderProgram::setConstants(const Params& params) {
  const ParamSchema* schema = params.schema();
  if (!schema) return;
  for (const PushConstantMember& m : reflection_.pushConstants) {
    const ParamDesc* d = schema->find(m.name);
    if (!d || m.components != 1) continue;
    switch (d->type) {
      case ParamType::Bool:
        setConstant(m.name, params.getBool(m.name) ? 1.0 : 0.0);
        break;
      case ParamType::Int:
        setConstant(m.name, double(params.getInt(m.name)));
        break;
      case ParamType::Float:
        setConstant(m.name, double(params.getFloat(m.name)));
        break;
      case ParamType::Choice:
        setConstant(m.name, params.getChoiceIndex(m.name));
        break;
      case ParamType::Path:
        break;  // a file name is no shader constant
    }
  }
}

void ShaderProgram::growPool(PoolSet& set) {
  constexpr uint32_t kSetsPerPool = 32;
  std::vector<VkDescriptorPoolSize> sizes;
  for (const ShaderBinding& b : reflection_.bindings) sizes.push_back({b.type, kSetsPerPool});
  VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  info.maxSets = kSetsPerPool;
  info.poolSizeCount = uint32_t(sizes.size());
  info.pPoolSizes = sizes.data();
  VkDescriptorPool pool = VK_NULL_HANDLE;
  vkCheck(vkCreateDescriptorPool(device_.handle(), &info, nullptr, &pool), "descriptor pool");
  set.pools.push_back(pool);
}

void ShaderProgram::prepareResources(VkCommandBuffer cmd) {
  for (size_t i = 0; i < bound_.size(); ++i) {
    const ShaderBinding& binding = reflection_.bindings[i];
    ResourceState state = binding.writable ? storageWrite() : storageRead();
    state.stage = pipelineStages_;
    if (bound_[i]->texture) {
      transitionTexture(cmd, *bound_[i]->texture, state);
    } else if (bound_[i]->buffer) {
      transitionBuffer(cmd, *bound_[i]->buffer, state);
    } else if (bound_[i]->accelerationStructure) {
      // Built and made visible (submitAndWait) when the scene was uploaded.
    } else {
      throw Error(name_ + ": descriptor '" + binding.name + "' was not bound before use");
    }
  }
}

void ShaderProgram::bindState(VkCommandBuffer cmd) {
  VkDevice dev = device_.handle();
  uint64_t frame = device_.frameCounter();
  if (poolSets_.size() != device_.framesInFlight()) poolSets_.resize(device_.framesInFlight());
  PoolSet& pools = poolSets_[frame % poolSets_.size()];
  if (pools.frame != frame) {
    // The frame that last used these pools has completed: its descriptor sets are free again.
    for (VkDescriptorPool pool : pools.pools) vkResetDescriptorPool(dev, pool, 0);
    pools.current = 0;
    pools.frame = frame;
  }
  VkDescriptorSet set = VK_NULL_HANDLE;
  if (!bound_.empty()) {
    while (true) {
      if (pools.current == pools.pools.size()) growPool(pools);
      VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
      alloc.descriptorPool = pools.pools[pools.current];
      alloc.descriptorSetCount = 1;
      alloc.pSetLayouts = &setLayout_;
      VkResult result = vkAllocateDescriptorSets(dev, &alloc, &set);
      if (result == VK_SUCCESS) break;
      if (result != VK_ERROR_OUT_OF_POOL_MEMORY && result != VK_ERROR_FRAGMENTED_POOL) {
        vkCheck(result, "vkAllocateDescriptorSets");
      }
      ++pools.current;
    }
    std::vector<VkWriteDescriptorSet> writes(bound_.size());
    std::vector<VkDescriptorImageInfo> images(bound_.size());
    std::vector<VkDescriptorBufferInfo> buffers(bound_.size());
    std::vector<VkWriteDescriptorSetAccelerationStructureKHR> accelerationStructures(bound_.size());
    for (size_t i = 0; i < bound_.size(); ++i) {
      const ShaderBinding& binding = reflection_.bindings[i];
      VkWriteDescriptorSet& w = writes[i];
      w = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
      w.dstSet = set;
      w.dstBinding = binding.binding;
      w.descriptorCount = 1;
      w.descriptorType = binding.type;
      if (bound_[i]->texture) {
        Texture& t = *bound_[i]->texture;
        images[i] = {t.sampler ? t.sampler : sampler(), t.view, VK_IMAGE_LAYOUT_GENERAL};
        w.pImageInfo = &images[i];
      } else if (bound_[i]->accelerationStructure) {
        VkWriteDescriptorSetAccelerationStructureKHR& a = accelerationStructures[i];
        a = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR};
        a.accelerationStructureCount = 1;
        a.pAccelerationStructures = &bound_[i]->accelerationStructure;
        w.pNext = &a;
      } else {
        buffers[i] = {bound_[i]->buffer->buffer, 0, VK_WHOLE_SIZE};
        w.pBufferInfo = &buffers[i];
      }
    }
    vkUpdateDescriptorSets(dev, uint32_t(writes.size()), writes.data(), 0, nullptr);
  }
  vkCmdBindPipeline(cmd, bindPoint_, pipeline_);
  if (set) vkCmdBindDescriptorSets(cmd, bindPoint_, layout_, 0, 1, &set, 0, nullptr);
  if (!constants_.empty()) {
    vkCmdPushConstants(cmd, layout_, stages_, 0, uint32_t(constants_.size()), constants_.data());
  }
}

VkSampler ShaderProgram::sampler() {
  if (!sampler_) {
    VkSamplerCreateInfo info{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
    info.magFilter = VK_FILTER_LINEAR;
    info.minFilter = VK_FILTER_LINEAR;
    info.addressModeU = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
    info.addressModeV = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
    info.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
    vkCheck(vkCreateSampler(device_.handle(), &info, nullptr, &sampler_), "vkCreateSampler");
  }
  return sampler_;
}

ComputeProgram::ComputeProgram(Device& device, ShaderLibrary& library, const std::string& name,
                               const ShaderDefines& defines)
    : ShaderProgram(device, name, VK_PIPELINE_BIND_POINT_COMPUTE, VK_SHADER_STAGE_COMPUTE_BIT,
                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT) {
  CompiledShader shader = library.compile(name, ShaderStage::Compute, defines);
  reflection_ = shader.reflection;
  VkShaderModule module = createModule(shader.spirv);
  createLayouts();
  VkComputePipelineCreateInfo pipelineInfo{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  pipelineInfo.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  pipelineInfo.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  pipelineInfo.stage.module = module;
  pipelineInfo.stage.pName = "main";
  pipelineInfo.layout = layout_;
  vkCheck(vkCreateComputePipelines(device.handle(), VK_NULL_HANDLE, 1, &pipelineInfo, nullptr,
                                   &pipeline_),
          "vkCreateComputePipelines");
}

void ComputeProgram::dispatch(VkCommandBuffer cmd, uint32_t threadsX, uint32_t threadsY,
                              uint32_t threadsZ) {
  prepareResources(cmd);
  bindState(cmd);
  auto groups = [](uint32_t threads, uint32_t size) { return (threads + size - 1) / size; };
  vkCmdDispatch(cmd, groups(threadsX, reflection_.workgroupSize[0]),
                groups(threadsY, reflection_.workgroupSize[1]),
                groups(threadsZ, reflection_.workgroupSize[2]));
}

namespace {

// One descriptor table for both stages: a name must mean the same binding in each.
ShaderReflection mergeReflections(const ShaderReflection& a, const ShaderReflection& b,
                                  const std::string& name) {
  ShaderReflection merged = a;
  for (const ShaderBinding& binding : b.bindings) {
    auto same = std::find_if(merged.bindings.begin(), merged.bindings.end(),
                             [&](const ShaderBinding& m) { return m.binding == binding.binding; });
    if (same == merged.bindings.end()) {
      merged.bindings.push_back(binding);
    } else if (same->name != binding.name || same->type != binding.type) {
      throw Error(name + ": binding " + std::to_string(binding.binding) + " is '" + same->name +
                  "' in the vertex shader but '" + binding.name + "' in the fragment shader");
    } else {
      same->writable = same->writable || binding.writable;
    }
  }
  std::sort(merged.bindings.begin(), merged.bindings.end(),
            [](const ShaderBinding& x, const ShaderBinding& y) { return x.binding < y.binding; });
  merged.pushConstantSize = std::max(a.pushConstantSize, b.pushConstantSize);
  for (const PushConstantMember& m : b.pushConstants) {
    bool known = std::any_of(merged.pushConstants.begin(), merged.pushConstants.end(),
                             [&](const PushConstantMember& x) { return x.name == m.name; });
    if (!known) merged.pushConstants.push_back(m);
  }
  return merged;
}

}  // namespace

GraphicsProgram::GraphicsProgram(Device& device, ShaderLibrary& library,
                                 const GraphicsProgramDesc& desc)
    : ShaderProgram(
          device, desc.vertexShader + "+" + desc.fragmentShader, VK_PIPELINE_BIND_POINT_GRAPHICS,
          VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT,
          VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT),
      desc_(desc) {
  CompiledShader vs = library.compile(desc.vertexShader, ShaderStage::Vertex, desc.defines);
  CompiledShader fs = library.compile(desc.fragmentShader, ShaderStage::Fragment, desc.defines);
  reflection_ = mergeReflections(vs.reflection, fs.reflection, name_);
  VkShaderModule vertexModule = createModule(vs.spirv);
  VkShaderModule fragmentModule = createModule(fs.spirv);
  createLayouts();

  VkPipelineShaderStageCreateInfo stages[2] = {
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO},
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO}};
  stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
  stages[0].module = vertexModule;
  stages[0].pName = "main";
  stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
  stages[1].module = fragmentModule;
  stages[1].pName = "main";
  VkPipelineVertexInputStateCreateInfo vertexInput{
      VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  VkPipelineInputAssemblyStateCreateInfo assembly{
      VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  VkPipelineViewportStateCreateInfo viewport{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  viewport.viewportCount = 1;
  viewport.scissorCount = 1;
  VkPipelineRasterizationStateCreateInfo raster{
      VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  raster.polygonMode = VK_POLYGON_MODE_FILL;
  raster.cullMode = desc.cullMode;
  raster.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
  raster.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo multisample{
      VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  multisample.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineDepthStencilStateCreateInfo depth{
      VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  depth.depthTestEnable = desc.depthFormat != Format::Unknown;
  depth.depthWriteEnable = depth.depthTestEnable;
  depth.depthCompareOp = VK_COMPARE_OP_GREATER;  // reversed-Z: near is 1, infinity 0
  std::vector<VkPipelineColorBlendAttachmentState> blends(desc.colorFormats.size());
  for (auto& b : blends) b.colorWriteMask = 0xf;
  VkPipelineColorBlendStateCreateInfo blend{
      VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  blend.attachmentCount = uint32_t(blends.size());
  blend.pAttachments = blends.data();
  VkDynamicState dynamicStates[] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
  VkPipelineDynamicStateCreateInfo dynamic{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
  dynamic.dynamicStateCount = 2;
  dynamic.pDynamicStates = dynamicStates;
  std::vector<VkFormat> colorFormats;
  for (Format f : desc.colorFormats) colorFormats.push_back(toVkFormat(f));
  VkPipelineRenderingCreateInfo rendering{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
  rendering.colorAttachmentCount = uint32_t(colorFormats.size());
  rendering.pColorAttachmentFormats = colorFormats.data();
  rendering.depthAttachmentFormat =
      desc.depthFormat == Format::Unknown ? VK_FORMAT_UNDEFINED : toVkFormat(desc.depthFormat);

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
  vkCheck(vkCreateGraphicsPipelines(device.handle(), VK_NULL_HANDLE, 1, &info, nullptr, &pipeline_),
          "vkCreateGraphicsPipelines");
}

void GraphicsProgram::draw(VkCommandBuffer cmd, const std::vector<Texture*>& colors, Texture* depth,
                           uint32_t vertexCount, const float clearColor[4]) {
  if (colors.size() != desc_.colorFormats.size()) {
    throw Error(name_ + ": " + std::to_string(colors.size()) + " colour attachments given, " +
                std::to_string(desc_.colorFormats.size()) + " declared");
  }
  prepareResources(cmd);
  uint32_t width = colors.empty() ? depth->width : colors[0]->width;
  uint32_t height = colors.empty() ? depth->height : colors[0]->height;
  std::vector<VkRenderingAttachmentInfo> attachments(colors.size());
  for (size_t i = 0; i < colors.size(); ++i) {
    VkRenderingAttachmentInfo& a = attachments[i];
    a = {VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    a.imageView = colors[i]->view;
    a.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    a.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    a.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    std::memcpy(a.clearValue.color.float32, clearColor, sizeof(float) * 4);
  }
  VkRenderingAttachmentInfo depthAttachment{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  if (depth) {
    depthAttachment.imageView = depth->view;
    depthAttachment.imageLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL;
    depthAttachment.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    depthAttachment.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    depthAttachment.clearValue.depthStencil = {0.0f, 0};
  }
  VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
  rendering.renderArea = {{0, 0}, {width, height}};
  rendering.layerCount = 1;
  rendering.colorAttachmentCount = uint32_t(attachments.size());
  rendering.pColorAttachments = attachments.data();
  rendering.pDepthAttachment = depth ? &depthAttachment : nullptr;
  vkCmdBeginRendering(cmd, &rendering);
  bindState(cmd);
  // Flip Y so +Y is up in clip space and row 0 of the image is the top, as in the path tracer.
  VkViewport viewport{0.0f, float(height), float(width), -float(height), 0.0f, 1.0f};
  VkRect2D scissor{{0, 0}, {width, height}};
  vkCmdSetViewport(cmd, 0, 1, &viewport);
  vkCmdSetScissor(cmd, 0, 1, &scissor);
  vkCmdDraw(cmd, vertexCount, 1, 0, 0);
  vkCmdEndRendering(cmd);
}

}  // namespace guidegraph
