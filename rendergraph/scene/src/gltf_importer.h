// The glTF importer, shared by its translation units: gltf_loader.cpp (the entry point,
// extension checks, the node hierarchy with its cameras, lights and meshes),
// gltf_accessors.cpp (buffer views, accessors and a primitive's vertex data) and
// gltf_materials.cpp (materials, glass, the spec-gloss conversion and textures). Not installed.
#pragma once

#include <tiny_gltf.h>

#include <cstdint>
#include <filesystem>
#include <glm/glm.hpp>
#include <optional>
#include <string>
#include <vector>

#include "guidegraph/scene.h"
#include "internal.h"

namespace guidegraph::detail {

// glTF texture references name a texture and a TEXCOORD set; textureInfo objects of base
// colour, emissive and metallic-roughness share one type, normal textures have their own.
struct TextureInfoView {
  int index = -1;
  int texCoord = 0;
  const tinygltf::ExtensionMap* extensions = nullptr;
};

// What a spec-gloss material said, kept until its textures are decoded.
struct SpecularGlossiness {
  uint32_t material = 0;
  glm::vec4 diffuseFactor{1.0f};
  glm::vec3 specularFactor{1.0f};
  float glossinessFactor = 1.0f;
  TextureRef specularGlossinessTexture;
};

// Vertex data of one primitive, in the primitive's local space.
struct PrimitiveData {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;   // empty: use flat face normals
  std::vector<glm::vec2> uvs;       // empty: zeros
  std::vector<glm::vec4> tangents;  // empty: none
  std::vector<uint32_t> indices;
};

// Validates a parsed tinygltf model and flattens it into a Scene (one use: run() once).
class GltfImporter {
 public:
  GltfImporter(const tinygltf::Model& model, const std::filesystem::path& path,
               const LoadOptions& options)
      : model_(model), path_(path), label_(detail::fileLabel(path)), options_(options) {}

  Scene run();

 private:
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(label_ + ": " + where + ": " + what);
  }

  // gltf_loader.cpp: extensions, node hierarchy, cameras, lights, meshes.
  void checkExtensions();
  std::vector<int> rootNodes() const;
  void visitNode(int index, const glm::mat4& parent, size_t depth = 0);
  void addCamera(const tinygltf::Node& node, const glm::mat4& world);
  void addLight(const tinygltf::Node& node, const glm::mat4& world, const std::string& where);
  void addMesh(int meshIndex, const glm::mat4& world);
  uint32_t materialFor(const tinygltf::Primitive& prim, const std::string& where);
  void appendPrimitive(const PrimitiveData& d, const glm::mat4& world, uint32_t material);

  // gltf_accessors.cpp: accessors and buffer views.
  // Validated location of an accessor's elements inside its buffer.
  struct AccessorView {
    const unsigned char* data = nullptr;  // null: no buffer view, elements are zero
    size_t stride = 0;
    size_t count = 0;
  };
  AccessorView viewOf(int bufferViewIndex, size_t byteOffset, size_t count, size_t elementSize,
                      size_t byteStride, const std::string& where) const;
  const tinygltf::Accessor& accessor(int index, const std::string& where) const;
  template <int N>
  std::vector<glm::vec<N, float>> readVectors(int index, const std::string& what) const;
  template <typename Decode, typename Vec>
  void applySparse(const tinygltf::Accessor& acc, const std::string& where, size_t elementSize,
                   Decode&& decode, std::vector<Vec>& out) const;
  std::vector<uint32_t> readIndices(int index, const std::string& primWhere) const;
  PrimitiveData readPrimitive(const tinygltf::Primitive& prim, const std::string& where) const;

  // gltf_materials.cpp: materials, glass, spec-gloss and textures.
  TextureRef textureRef(const TextureInfoView& info, const std::string& where);
  TextureTransform textureTransform(const tinygltf::Value& ext, const std::string& where,
                                    int& texCoord) const;
  std::optional<float> extensionNumber(const tinygltf::Value& ext, const std::string& key,
                                       const std::string& where, double lo, double hi,
                                       const std::string& expected) const;
  static std::string jsonOf(const tinygltf::Value& v);
  const tinygltf::Value* materialExtension(const tinygltf::Material& src, const std::string& name,
                                           const std::string& where) const;
  void readGlass(const tinygltf::Material& src, const std::string& where, Material& m);
  Material convertMaterial(const tinygltf::Material& src, int index);
  void readSpecularGlossiness(const tinygltf::Value& ext, int index, const std::string& where,
                              Material& m);
  glm::vec4 meanColor(const TextureRef& ref, bool srgb, glm::vec4 fallback) const;
  void convertSpecularGlossiness(const SpecularGlossiness& sg);
  std::vector<bool> srgbTextures() const;
  void loadTextures();
  DecodedImage decodeImage(int index) const;

  const tinygltf::Model& model_;
  std::filesystem::path path_;
  std::string label_;
  LoadOptions options_;
  Scene scene_;
  std::optional<uint32_t> defaultMaterial_;
  std::vector<SpecularGlossiness> specularGlossiness_;
};

}  // namespace guidegraph::detail
