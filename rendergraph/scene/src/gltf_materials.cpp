// glTF materials and textures: metallic-roughness, glass, KHR_texture_transform, the
// KHR_materials_pbrSpecularGlossiness conversion, samplers and image decoding.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <glm/gtc/type_ptr.hpp>
#include <limits>
#include <map>

#include "gltf_importer.h"
#include "internal.h"

namespace guidegraph {
namespace {

using detail::TextureInfoView;

TextureInfoView textureInfoOf(const tinygltf::TextureInfo& info) {
  return {info.index, info.texCoord, &info.extensions};
}
TextureInfoView textureInfoOf(const tinygltf::NormalTextureInfo& info) {
  return {info.index, info.texCoord, &info.extensions};
}

// A textureInfo given as the raw extension JSON (KHR_materials_pbrSpecularGlossiness's
// textures reach us only as tinygltf::Value).
TextureInfoView textureInfoOf(const tinygltf::Value& info,
                              tinygltf::ExtensionMap& extensionsStorage) {
  TextureInfoView view;
  if (!info.IsObject()) return view;
  if (info.Get("index").IsInt()) view.index = info.Get("index").GetNumberAsInt();
  if (info.Get("texCoord").IsInt()) view.texCoord = info.Get("texCoord").GetNumberAsInt();
  const tinygltf::Value& extensions = info.Get("extensions");
  if (extensions.IsObject())
    for (const std::string& key : extensions.Keys()) extensionsStorage[key] = extensions.Get(key);
  view.extensions = &extensionsStorage;
  return view;
}

float srgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// --- KHR_materials_pbrSpecularGlossiness -> metallic-roughness ---------------------------------
// The conversion of the Khronos sample viewer and glTF-Transform: solve for the metallic value
// that reproduces the specular colour's perceived brightness over the diffuse one, then
// blend the base colour from the diffuse (dielectric) and specular (metal) interpretations.

constexpr float kDielectricSpecular = 0.04f;

float perceivedBrightness(const glm::vec3& c) {
  return std::sqrt(0.299f * c.r * c.r + 0.587f * c.g * c.g + 0.114f * c.b * c.b);
}

float solveMetallic(float diffuse, float specular, float oneMinusSpecularStrength) {
  if (specular < kDielectricSpecular) return 0.0f;
  float a = kDielectricSpecular;
  float b = diffuse * oneMinusSpecularStrength / (1.0f - kDielectricSpecular) + specular -
            2.0f * kDielectricSpecular;
  float c = kDielectricSpecular - specular;
  float discriminant = std::max(b * b - 4.0f * a * c, 0.0f);
  return std::clamp((-b + std::sqrt(discriminant)) / (2.0f * a), 0.0f, 1.0f);
}

struct MetalRough {
  glm::vec3 baseColor{1.0f};
  float metallic = 0.0f;
};

// Linear diffuse and specular colours to a linear base colour and metallic value.
MetalRough specularGlossinessToMetalRough(const glm::vec3& diffuse, const glm::vec3& specular) {
  float oneMinusSpecularStrength = 1.0f - std::max({specular.r, specular.g, specular.b});
  MetalRough out;
  out.metallic = solveMetallic(perceivedBrightness(diffuse), perceivedBrightness(specular),
                               oneMinusSpecularStrength);
  constexpr float kEpsilon = 1e-6f;
  glm::vec3 fromDiffuse = diffuse * oneMinusSpecularStrength / (1.0f - kDielectricSpecular) /
                          std::max(1.0f - out.metallic, kEpsilon);
  glm::vec3 fromSpecular =
      (specular - kDielectricSpecular * (1.0f - out.metallic)) / std::max(out.metallic, kEpsilon);
  out.baseColor = glm::clamp(glm::mix(fromDiffuse, fromSpecular, out.metallic * out.metallic),
                             glm::vec3(0.0f), glm::vec3(1.0f));
  return out;
}

bool isDataUri(const std::string& uri) {
  return uri.rfind("data:", 0) == 0;
}

WrapMode toWrapMode(int wrap) {
  switch (wrap) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
      return WrapMode::ClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
      return WrapMode::MirroredRepeat;
    default:
      return WrapMode::Repeat;
  }
}

Sampler toSampler(const tinygltf::Sampler& s) {
  Sampler sampler;
  sampler.wrapS = toWrapMode(s.wrapS);
  sampler.wrapT = toWrapMode(s.wrapT);
  sampler.magFilter =
      s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST ? FilterMode::Nearest : FilterMode::Linear;
  switch (s.minFilter) {
    case TINYGLTF_TEXTURE_FILTER_NEAREST:
      sampler.minFilter = FilterMode::Nearest;
      sampler.mipmaps = false;
      break;
    case TINYGLTF_TEXTURE_FILTER_LINEAR:
      sampler.mipmaps = false;
      break;
    case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST:
    case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_LINEAR:
      sampler.minFilter = FilterMode::Nearest;
      break;
    default:
      break;  // LINEAR_MIPMAP_*, or unspecified
  }
  return sampler;
}

}  // namespace

namespace detail {

// --- materials and textures -----------------------------------------------------------------

TextureRef GltfImporter::textureRef(const TextureInfoView& info, const std::string& where) {
  if (info.index < 0) return {};
  if (info.index >= static_cast<int>(model_.textures.size()))
    fail(where + ".index", "texture " + std::to_string(info.index) + " does not exist");
  TextureRef ref;
  ref.texture = info.index;
  int texCoord = info.texCoord;
  if (info.extensions) {
    auto it = info.extensions->find("KHR_texture_transform");
    if (it != info.extensions->end())
      ref.transform =
          textureTransform(it->second, where + ".extensions.KHR_texture_transform", texCoord);
  }
  if (texCoord != 0) {
    // Only TEXCOORD_0 reaches the vertex array; the reference is kept for completeness.
    scene_.warnings.push_back(where + ": uses TEXCOORD_" + std::to_string(texCoord) +
                              ", only TEXCOORD_0 is loaded");
  }
  ref.texCoord = static_cast<uint32_t>(std::max(texCoord, 0));
  return ref;
}

// Reads KHR_texture_transform; its texCoord, when given, overrides the textureInfo's.
TextureTransform GltfImporter::textureTransform(const tinygltf::Value& ext,
                                                const std::string& where, int& texCoord) const {
  if (!ext.IsObject()) fail(where, "expected an object");
  auto number = [&](const tinygltf::Value& v, const std::string& field) {
    double d = v.GetNumberAsDouble();
    if (!v.IsNumber() || !std::isfinite(d) || std::abs(d) > 3.4e38)
      fail(where + "." + field, "expected a finite number");
    return static_cast<float>(d);
  };
  auto vec2 = [&](const char* field, glm::vec2 fallback) {
    if (!ext.Has(field)) return fallback;
    const tinygltf::Value& v = ext.Get(field);
    if (!v.IsArray() || v.ArrayLen() != 2) fail(where + "." + field, "expected 2 numbers");
    return glm::vec2(number(v.Get(0), std::string(field) + "[0]"),
                     number(v.Get(1), std::string(field) + "[1]"));
  };
  TextureTransform t;
  t.offset = vec2("offset", glm::vec2(0.0f));
  t.scale = vec2("scale", glm::vec2(1.0f));
  if (ext.Has("rotation")) t.rotation = number(ext.Get("rotation"), "rotation");
  if (ext.Has("texCoord")) {
    const tinygltf::Value& v = ext.Get("texCoord");
    if (!v.IsInt() || v.GetNumberAsInt() < 0)
      fail(where + ".texCoord", "expected a non-negative integer");
    texCoord = v.GetNumberAsInt();
  }
  return t;
}

// --- glass: KHR_materials_transmission, KHR_materials_ior, KHR_materials_volume ------------

// An optional number field of a material extension, which must lie in [lo, hi]; `expected`
// says so in words for the error.
std::optional<float> GltfImporter::extensionNumber(const tinygltf::Value& ext,
                                                   const std::string& key, const std::string& where,
                                                   double lo, double hi,
                                                   const std::string& expected) const {
  if (!ext.Has(key)) return std::nullopt;
  const tinygltf::Value& v = ext.Get(key);
  double x = v.IsNumber() ? v.GetNumberAsDouble() : std::nan("");
  if (!v.IsNumber() || !std::isfinite(x) || x < lo || x > hi)
    fail(where + "." + key, "expected " + expected + ", got " + jsonOf(v));
  return static_cast<float>(x);
}

std::string GltfImporter::jsonOf(const tinygltf::Value& v) {
  if (v.IsNumber()) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", v.GetNumberAsDouble());
    return text;
  }
  if (v.IsString()) return "\"" + v.Get<std::string>() + "\"";
  if (v.IsArray()) return "an array";
  if (v.IsObject()) return "an object";
  if (v.IsBool()) return v.Get<bool>() ? "true" : "false";
  return "null";
}

const tinygltf::Value* GltfImporter::materialExtension(const tinygltf::Material& src,
                                                       const std::string& name,
                                                       const std::string& where) const {
  auto it = src.extensions.find(name);
  if (it == src.extensions.end()) return nullptr;
  if (!it->second.IsObject()) fail(where + ".extensions." + name, "expected an object");
  return &it->second;
}

void GltfImporter::readGlass(const tinygltf::Material& src, const std::string& where, Material& m) {
  const double inf = std::numeric_limits<double>::infinity();
  if (const tinygltf::Value* ext = materialExtension(src, "KHR_materials_transmission", where)) {
    std::string at = where + ".extensions.KHR_materials_transmission";
    if (auto f = extensionNumber(*ext, "transmissionFactor", at, 0.0, 1.0, "a number in [0, 1]"))
      m.transmissionFactor = *f;
    if (ext->Has("transmissionTexture")) {
      const tinygltf::Value& t = ext->Get("transmissionTexture");
      std::string tat = at + ".transmissionTexture";
      if (!t.IsObject() || !t.Get("index").IsInt())
        fail(tat, "expected a textureInfo object with an integer index");
      tinygltf::ExtensionMap extensions;
      m.transmissionTexture = textureRef(textureInfoOf(t, extensions), tat);
    }
  }
  if (const tinygltf::Value* ext = materialExtension(src, "KHR_materials_ior", where)) {
    std::string at = where + ".extensions.KHR_materials_ior";
    if (auto ior = extensionNumber(*ext, "ior", at, 0.0, inf, "0 or a number >= 1")) {
      if (*ior != 0.0f && *ior < 1.0f)
        fail(at + ".ior", "expected 0 or a number >= 1, got " + jsonOf(ext->Get("ior")));
      m.ior = *ior;
    }
  }
  if (const tinygltf::Value* ext = materialExtension(src, "KHR_materials_volume", where)) {
    std::string at = where + ".extensions.KHR_materials_volume";
    if (auto t = extensionNumber(*ext, "thicknessFactor", at, 0.0, inf, "a number >= 0"))
      m.thicknessFactor = *t;
    if (auto d = extensionNumber(*ext, "attenuationDistance", at, 0.0, inf, "a number > 0")) {
      if (!(*d > 0.0f)) fail(at + ".attenuationDistance", "expected a number > 0, got 0");
      m.attenuationDistance = *d;
    }
    if (ext->Has("attenuationColor")) {
      const tinygltf::Value& c = ext->Get("attenuationColor");
      bool ok = c.IsArray() && c.ArrayLen() == 3;
      for (size_t i = 0; ok && i < 3; ++i) {
        double x = c.Get(int(i)).IsNumber() ? c.Get(int(i)).GetNumberAsDouble() : -1.0;
        ok = x >= 0.0 && x <= 1.0;
        if (ok) m.attenuationColor[int(i)] = static_cast<float>(x);
      }
      if (!ok) fail(at + ".attenuationColor", "expected 3 numbers in [0, 1]");
    }
  }
}

Material GltfImporter::convertMaterial(const tinygltf::Material& src, int index) {
  std::string where = "materials[" + std::to_string(index) + "]";
  const tinygltf::PbrMetallicRoughness& pbr = src.pbrMetallicRoughness;
  Material m;
  m.name = src.name;
  if (pbr.baseColorFactor.size() == 4)
    m.baseColorFactor = glm::vec4(glm::make_vec4(pbr.baseColorFactor.data()));
  m.metallicFactor = static_cast<float>(pbr.metallicFactor);
  m.roughnessFactor = static_cast<float>(pbr.roughnessFactor);
  if (src.emissiveFactor.size() == 3)
    m.emissiveFactor = glm::vec3(glm::make_vec3(src.emissiveFactor.data()));
  auto strength = src.extensions.find("KHR_materials_emissive_strength");
  if (strength != src.extensions.end() && strength->second.IsObject()) {
    const tinygltf::Value& s = strength->second.Get("emissiveStrength");
    if (s.IsNumber()) m.emissiveStrength = static_cast<float>(s.GetNumberAsDouble());
  }
  auto specular = src.extensions.find("KHR_materials_specular");
  if (specular != src.extensions.end() && specular->second.IsObject()) {
    const tinygltf::Value& f = specular->second.Get("specularFactor");
    if (f.IsNumber()) m.specularFactor = static_cast<float>(f.GetNumberAsDouble());
  }
  readGlass(src, where, m);
  if (src.alphaMode == "MASK")
    m.alphaMode = AlphaMode::Mask;
  else if (src.alphaMode == "BLEND")
    m.alphaMode = AlphaMode::Blend;
  m.alphaCutoff = static_cast<float>(src.alphaCutoff);
  m.doubleSided = src.doubleSided;
  m.normalScale = static_cast<float>(src.normalTexture.scale);
  m.baseColorTexture = textureRef(textureInfoOf(pbr.baseColorTexture),
                                  where + ".pbrMetallicRoughness.baseColorTexture");
  m.metallicRoughnessTexture = textureRef(textureInfoOf(pbr.metallicRoughnessTexture),
                                          where + ".pbrMetallicRoughness.metallicRoughnessTexture");
  m.normalTexture = textureRef(textureInfoOf(src.normalTexture), where + ".normalTexture");
  m.emissiveTexture = textureRef(textureInfoOf(src.emissiveTexture), where + ".emissiveTexture");
  auto specGloss = src.extensions.find("KHR_materials_pbrSpecularGlossiness");
  if (specGloss != src.extensions.end())
    readSpecularGlossiness(specGloss->second, index,
                           where + ".extensions.KHR_materials_pbrSpecularGlossiness", m);
  return m;
}

// The spec-gloss parameters replace pbrMetallicRoughness (the extension's own rule); the
// colours are converted once the textures are decoded (convertSpecularGlossiness).
void GltfImporter::readSpecularGlossiness(const tinygltf::Value& ext, int index,
                                          const std::string& where, Material& m) {
  if (!ext.IsObject()) fail(where, "expected an object");
  // `count` numbers in [0, 1]: an array, or a plain number when count is 1.
  auto numbers = [&](const char* field, int count, float* out) {
    if (!ext.Has(field)) return;
    const tinygltf::Value& v = ext.Get(field);
    auto unit = [&](const tinygltf::Value& n, const std::string& at) {
      double d = n.GetNumberAsDouble();
      if (!n.IsNumber() || !(d >= 0.0 && d <= 1.0)) fail(at, "expected a number in [0, 1]");
      return static_cast<float>(d);
    };
    if (count == 1) {
      out[0] = unit(v, where + "." + field);
      return;
    }
    if (!v.IsArray() || static_cast<int>(v.ArrayLen()) != count)
      fail(where + "." + field, "expected " + std::to_string(count) + " numbers");
    for (int i = 0; i < count; ++i)
      out[i] = unit(v.Get(i), where + "." + field + "[" + std::to_string(i) + "]");
  };
  SpecularGlossiness sg;
  sg.material = static_cast<uint32_t>(index);
  numbers("diffuseFactor", 4, &sg.diffuseFactor.x);
  numbers("specularFactor", 3, &sg.specularFactor.x);
  numbers("glossinessFactor", 1, &sg.glossinessFactor);
  tinygltf::ExtensionMap diffuseExtensions, specularExtensions;
  m.baseColorTexture = textureRef(textureInfoOf(ext.Get("diffuseTexture"), diffuseExtensions),
                                  where + ".diffuseTexture");
  sg.specularGlossinessTexture =
      textureRef(textureInfoOf(ext.Get("specularGlossinessTexture"), specularExtensions),
                 where + ".specularGlossinessTexture");
  m.metallicRoughnessTexture = {};
  specularGlossiness_.push_back(sg);
}

// Mean linear colour of a decoded texture (sRGB-decoded where `srgb`), or `fallback` when
// it has no texels (textures not loaded).
glm::vec4 GltfImporter::meanColor(const TextureRef& ref, bool srgb, glm::vec4 fallback) const {
  if (!ref.valid()) return fallback;
  const SceneTexture& t = scene_.textures[size_t(ref.texture)];
  size_t pixels = size_t(t.width) * t.height;
  if (pixels == 0 || t.rgba8.size() < pixels * 4) return fallback;
  glm::dvec4 sum(0.0);
  for (size_t i = 0; i < pixels; ++i) {
    for (int c = 0; c < 4; ++c) {
      float v = t.rgba8[4 * i + size_t(c)] / 255.0f;
      sum[c] += (srgb && c < 3) ? srgbToLinear(v) : v;
    }
  }
  return glm::vec4(sum / double(pixels));
}

// Converts one spec-gloss material. Exact for factors; with textures, see docs/scenes.md:
// the diffuse texture is kept as the base colour texture, scaled so its mean becomes the
// converted base colour, and a specular-glossiness texture becomes a new metallic-roughness
// texture whose metallic values are solved per texel against the mean diffuse colour.
void GltfImporter::convertSpecularGlossiness(const SpecularGlossiness& sg) {
  Material& m = scene_.materials[sg.material];
  glm::vec4 diffuseMean = sg.diffuseFactor * meanColor(m.baseColorTexture, true, glm::vec4(1.0f));
  glm::vec4 specGlossMean = meanColor(sg.specularGlossinessTexture, true, glm::vec4(1.0f));
  glm::vec3 specularMean = sg.specularFactor * glm::vec3(specGlossMean);
  MetalRough converted = specularGlossinessToMetalRough(glm::vec3(diffuseMean), specularMean);

  glm::vec3 baseColor = converted.baseColor;
  if (m.baseColorTexture.valid()) {
    // The texture multiplies the factor: choose the factor that maps the texture's mean to
    // the converted colour.
    glm::vec3 textureMean =
        glm::vec3(diffuseMean) / glm::max(glm::vec3(sg.diffuseFactor), glm::vec3(1e-6f));
    baseColor = glm::clamp(converted.baseColor / glm::max(textureMean, glm::vec3(1e-6f)),
                           glm::vec3(0.0f), glm::vec3(1.0f));
  }
  m.baseColorFactor = glm::vec4(baseColor, sg.diffuseFactor.a);
  m.metallicFactor = converted.metallic;
  m.roughnessFactor = 1.0f - sg.glossinessFactor * specGlossMean.a;
  if (!sg.specularGlossinessTexture.valid()) return;

  const SceneTexture& source = scene_.textures[size_t(sg.specularGlossinessTexture.texture)];
  SceneTexture metalRough;
  metalRough.name = source.name + " (metallic-roughness from specular-glossiness)";
  metalRough.width = source.width;
  metalRough.height = source.height;
  metalRough.sampler = source.sampler;
  size_t pixels = size_t(source.width) * source.height;
  if (source.rgba8.size() >= pixels * 4) {
    metalRough.rgba8.resize(pixels * 4);
    for (size_t i = 0; i < pixels; ++i) {
      const uint8_t* texel = &source.rgba8[4 * i];
      glm::vec3 specular = sg.specularFactor * glm::vec3(srgbToLinear(texel[0] / 255.0f),
                                                         srgbToLinear(texel[1] / 255.0f),
                                                         srgbToLinear(texel[2] / 255.0f));
      float glossiness = sg.glossinessFactor * texel[3] / 255.0f;
      MetalRough local = specularGlossinessToMetalRough(glm::vec3(diffuseMean), specular);
      uint8_t* out = &metalRough.rgba8[4 * i];
      out[0] = 255;  // occlusion: none
      out[1] = static_cast<uint8_t>(std::lround((1.0f - glossiness) * 255.0f));
      out[2] = static_cast<uint8_t>(std::lround(local.metallic * 255.0f));
      out[3] = 255;
    }
  }
  m.metallicFactor = 1.0f;
  m.roughnessFactor = 1.0f;
  m.metallicRoughnessTexture = sg.specularGlossinessTexture;
  m.metallicRoughnessTexture.texture = static_cast<int32_t>(scene_.textures.size());
  scene_.textures.push_back(std::move(metalRough));
}

// glTF stores base colour and emissive textures sRGB-encoded, everything else linear.
std::vector<bool> GltfImporter::srgbTextures() const {
  std::vector<bool> srgb(model_.textures.size(), false);
  for (const Material& m : scene_.materials) {
    if (m.baseColorTexture.valid()) srgb[m.baseColorTexture.texture] = true;
    if (m.emissiveTexture.valid()) srgb[m.emissiveTexture.texture] = true;
  }
  return srgb;
}

void GltfImporter::loadTextures() {
  std::vector<bool> srgb = srgbTextures();
  std::map<int, detail::DecodedImage> decoded;  // images may be shared by several textures
  for (size_t i = 0; i < model_.textures.size(); ++i) {
    const tinygltf::Texture& src = model_.textures[i];
    std::string where = "textures[" + std::to_string(i) + "]";
    SceneTexture texture;
    texture.name = src.name;
    texture.srgb = srgb[i];
    if (src.sampler >= static_cast<int>(model_.samplers.size()))
      fail(where + ".sampler", "sampler " + std::to_string(src.sampler) + " does not exist");
    if (src.sampler >= 0) texture.sampler = toSampler(model_.samplers[src.sampler]);
    if (src.source < 0) {
      // e.g. only a KHR_texture_basisu / EXT_texture_webp source: stay white.
      scene_.warnings.push_back(where + ": no PNG/JPEG source, left blank");
    } else if (src.source >= static_cast<int>(model_.images.size())) {
      fail(where + ".source", "image " + std::to_string(src.source) + " does not exist");
    } else if (options_.loadTextures) {
      auto it = decoded.find(src.source);
      if (it == decoded.end()) it = decoded.emplace(src.source, decodeImage(src.source)).first;
      texture.width = it->second.width;
      texture.height = it->second.height;
      texture.rgba8 = it->second.rgba8;
    }
    if (texture.name.empty()) texture.name = model_.images[std::max(src.source, 0)].name;
    scene_.textures.push_back(std::move(texture));
  }
}

detail::DecodedImage GltfImporter::decodeImage(int index) const {
  const tinygltf::Image& image = model_.images[index];
  std::string where = label_ + ": images[" + std::to_string(index) + "]";
  bool external = !image.uri.empty() && !isDataUri(image.uri);
  if (image.image.empty() && external) {
    // tinygltf only warns about missing external images; for us a missing texture is fatal.
    std::filesystem::path file = path_.parent_path() / image.uri;
    std::error_code ec;
    if (!std::filesystem::exists(file, ec))
      throw Error(where + ".uri: texture file not found: " + file.string());
    if (std::filesystem::is_regular_file(file, ec) && std::filesystem::file_size(file, ec) == 0)
      throw Error(where + ".uri: texture file is empty (0 bytes): " + file.string());
    throw Error(where + ".uri: cannot read texture file: " + file.string());
  }
  std::string hint = external ? image.uri : image.mimeType;
  return detail::decodeImageRgba8(image.image, hint, where);
}

}  // namespace detail
}  // namespace guidegraph
