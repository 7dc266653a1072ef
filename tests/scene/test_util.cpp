#include "test_util.h"

#include <array>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace guidegraph::test {

std::filesystem::path scenesDir() {
  if (const char* env = std::getenv("GUIDEGRAPH_TEST_SCENES_DIR")) return env;
  return GUIDEGRAPH_TEST_SCENES_DIR;
}

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  std::random_device rd;
  for (int attempt = 0; attempt < 100; ++attempt) {
    auto candidate =
        std::filesystem::temp_directory_path() /
        ("guidegraph-scene-test-" + std::to_string(rd()) + "-" + std::to_string(counter++));
    if (std::filesystem::create_directory(candidate)) {
      path_ = candidate;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary directory");
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

void writeFile(const std::filesystem::path& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary);
  out << contents;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string base64(const std::vector<uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t chunk = uint32_t(bytes[i]) << 16;
    if (i + 1 < bytes.size()) chunk |= uint32_t(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) chunk |= bytes[i + 2];
    out += kAlphabet[(chunk >> 18) & 63];
    out += kAlphabet[(chunk >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(chunk >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[chunk & 63] : '=';
  }
  return out;
}

namespace {

uint32_t crc32(const uint8_t* data, size_t n, uint32_t crc = 0) {
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void putBigEndian(std::vector<uint8_t>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<uint8_t>(v >> s));
}

void putChunk(std::vector<uint8_t>& png, const char type[4], const std::vector<uint8_t>& data) {
  putBigEndian(png, static_cast<uint32_t>(data.size()));
  std::vector<uint8_t> typed(type, type + 4);
  typed.insert(typed.end(), data.begin(), data.end());
  png.insert(png.end(), typed.begin(), typed.end());
  putBigEndian(png, crc32(typed.data(), typed.size()));
}

}  // namespace

std::vector<uint8_t> encodePng(uint32_t width, uint32_t height, const std::vector<uint8_t>& rgba) {
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<uint8_t> header;
  putBigEndian(header, width);
  putBigEndian(header, height);
  header.insert(header.end(), {8, 6, 0, 0, 0});  // 8-bit RGBA, no interlace
  putChunk(png, "IHDR", header);

  // Scanlines with filter byte 0, wrapped in zlib "stored" deflate blocks.
  std::vector<uint8_t> raw;
  for (uint32_t y = 0; y < height; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), rgba.begin() + y * width * 4, rgba.begin() + (y + 1) * width * 4);
  }
  std::vector<uint8_t> z = {0x78, 0x01};
  size_t pos = 0;
  do {
    size_t len = std::min<size_t>(65535, raw.size() - pos);
    z.push_back(pos + len >= raw.size() ? 1 : 0);  // BFINAL on the last block, BTYPE = stored
    z.push_back(len & 0xff);
    z.push_back(len >> 8);
    z.push_back(~len & 0xff);
    z.push_back((~len >> 8) & 0xff);
    z.insert(z.end(), raw.begin() + pos, raw.begin() + pos + len);
    pos += len;
  } while (pos < raw.size());
  uint32_t a = 1, b = 0;
  for (uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  putBigEndian(z, (b << 16) | a);
  putChunk(png, "IDAT", z);
  putChunk(png, "IEND", {});
  return png;
}

GltfBuilder::GltfBuilder() {
  doc_ = {{"asset", {{"version", "2.0"}}},
          {"scene", 0},
          {"scenes", {{{"nodes", nlohmann::json::array()}}}},
          {"nodes", nlohmann::json::array()},
          {"accessors", nlohmann::json::array()},
          {"bufferViews", nlohmann::json::array()}};
}

int GltfBuilder::addBufferView(const void* data, size_t bytes) {
  while (bin_.size() % 4) bin_.push_back(0);
  size_t offset = bin_.size();
  const auto* p = static_cast<const uint8_t*>(data);
  bin_.insert(bin_.end(), p, p + bytes);
  int view = static_cast<int>(doc_["bufferViews"].size());
  doc_["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
  return view;
}

int GltfBuilder::addAccessor(const void* data, size_t bytes, int componentType, size_t count,
                             const std::string& type) {
  int view = addBufferView(data, bytes);
  int accessor = static_cast<int>(doc_["accessors"].size());
  doc_["accessors"].push_back(
      {{"bufferView", view}, {"componentType", componentType}, {"count", count}, {"type", type}});
  return accessor;
}

int GltfBuilder::addFloats(const std::vector<float>& values, const std::string& type) {
  size_t n = type == "VEC2" ? 2 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 1;
  return addAccessor(values.data(), values.size() * sizeof(float), 5126, values.size() / n, type);
}

int GltfBuilder::addIndicesU8(const std::vector<uint8_t>& v) {
  return addAccessor(v.data(), v.size(), 5121, v.size(), "SCALAR");
}
int GltfBuilder::addIndicesU16(const std::vector<uint16_t>& v) {
  return addAccessor(v.data(), v.size() * 2, 5123, v.size(), "SCALAR");
}
int GltfBuilder::addIndicesU32(const std::vector<uint32_t>& v) {
  return addAccessor(v.data(), v.size() * 4, 5125, v.size(), "SCALAR");
}

int GltfBuilder::addNode(nlohmann::json node, bool root) {
  int index = static_cast<int>(doc_["nodes"].size());
  doc_["nodes"].push_back(std::move(node));
  if (root) doc_["scenes"][0]["nodes"].push_back(index);
  return index;
}

std::string GltfBuilder::str() const {
  nlohmann::json doc = doc_;
  nlohmann::json buffers = {{{"byteLength", bin_.size()},
                             {"uri", "data:application/octet-stream;base64," + base64(bin_)}}};
  for (const nlohmann::json& extra : doc_.value("buffers", nlohmann::json::array()))
    buffers.push_back(extra);
  doc["buffers"] = buffers;
  return doc.dump(1);
}

std::string GltfBuilder::glb() const {
  nlohmann::json doc = doc_;
  nlohmann::json buffers = {{{"byteLength", bin_.size()}}};
  for (const nlohmann::json& extra : doc_.value("buffers", nlohmann::json::array()))
    buffers.push_back(extra);
  doc["buffers"] = buffers;
  std::string json = doc.dump();
  while (json.size() % 4) json += ' ';
  std::string bin(bin_.begin(), bin_.end());
  while (bin.size() % 4) bin += '\0';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  return "glTF" + u32(2) + u32(uint32_t(12 + 8 + json.size() + 8 + bin.size())) +
         u32(uint32_t(json.size())) + "JSON" + json + u32(uint32_t(bin.size())) + "BIN" +
         std::string(1, '\0') + bin;
}

BvhTriangle sceneTriangle(const Scene& scene, uint32_t t) {
  glm::uvec3 tri = scene.triangle(t);
  BvhTriangle b;
  b.v0 = scene.vertices[tri.x].position;
  b.v1 = scene.vertices[tri.y].position;
  b.v2 = scene.vertices[tri.z].position;
  b.triangleIndex = t;
  return b;
}

std::vector<Ray> randomRays(const Scene& scene, size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  glm::vec3 lo = scene.bounds.min - 0.05f * scene.bounds.diagonal();
  glm::vec3 hi = scene.bounds.max + 0.05f * scene.bounds.diagonal();
  std::vector<Ray> rays;
  for (size_t i = 0; i < count; ++i) {
    Ray ray;
    ray.origin = glm::mix(lo, hi, glm::vec3(u01(rng), u01(rng), u01(rng)));
    if (i % 2 == 0 || scene.triangleCount() == 0) {
      float z = 1.0f - 2.0f * u01(rng);
      float phi = 6.28318530718f * u01(rng);
      float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
      ray.direction = {r * std::cos(phi), r * std::sin(phi), z};
    } else {
      auto t = static_cast<uint32_t>(u01(rng) * scene.triangleCount()) %
               static_cast<uint32_t>(scene.triangleCount());
      BvhTriangle tri = sceneTriangle(scene, t);
      float a = u01(rng), b = u01(rng);
      if (a + b > 1.0f) a = 1.0f - a, b = 1.0f - b;
      glm::vec3 target = tri.v0 + a * (tri.v1 - tri.v0) + b * (tri.v2 - tri.v0);
      ray.direction = target - ray.origin;
      if (glm::length(ray.direction) == 0.0f) ray.direction = {0, 1, 0};
    }
    rays.push_back(ray);
  }
  return rays;
}

std::optional<Hit> bruteForceClosest(const Scene& scene, const Ray& ray) {
  Ray current = ray;
  std::optional<Hit> closest;
  WatertightRay sheared = prepareWatertight(ray);
  for (uint32_t t = 0; t < scene.triangleCount(); ++t) {
    if (auto hit = intersectTriangle(current, sheared, sceneTriangle(scene, t))) {
      closest = hit;
      current.tMax = hit->t;
    }
  }
  return closest;
}

bool bruteForceAny(const Scene& scene, const Ray& ray) {
  WatertightRay sheared = prepareWatertight(ray);
  for (uint32_t t = 0; t < scene.triangleCount(); ++t)
    if (intersectTriangle(ray, sheared, sceneTriangle(scene, t))) return true;
  return false;
}

void TestMesh::append(const TestMesh& other) {
  auto base = static_cast<uint32_t>(positions.size());
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  for (uint32_t i : other.indices) indices.push_back(base + i);
}

TestMesh sliverMesh(size_t count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  auto unitVector = [&] {
    float z = 1.0f - 2.0f * u01(rng), phi = 6.28318530718f * u01(rng);
    float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    return glm::vec3(r * std::cos(phi), r * std::sin(phi), z);
  };
  TestMesh m;
  for (size_t i = 0; i < count; ++i) {
    float length = 0.3f + 0.6f * u01(rng);
    glm::vec3 along = unitVector();
    glm::vec3 across = glm::normalize(glm::cross(along, unitVector()));
    glm::vec3 start = glm::vec3(u01(rng), u01(rng), u01(rng)) * (1.0f - length) +
                      glm::vec3(0.5f * length) - 0.5f * length * along;
    auto base = static_cast<uint32_t>(m.positions.size());
    m.positions.insert(
        m.positions.end(),
        {start, start + length * along, start + 0.5f * length * along + length / 300.0f * across});
    m.indices.insert(m.indices.end(), {base, base + 1, base + 2});
  }
  return m;
}

TestMesh sliverSphere(glm::vec3 centre, float radius, uint32_t segments, uint32_t bands) {
  TestMesh m;
  m.positions.push_back(centre + glm::vec3(0, radius, 0));  // north pole: vertex 0
  for (uint32_t b = 1; b < bands; ++b) {
    float theta = 3.14159265f * float(b) / float(bands);
    for (uint32_t k = 0; k < segments; ++k) {
      float phi = 6.28318530718f * float(k) / float(segments);
      m.positions.push_back(centre + radius * glm::vec3(std::sin(theta) * std::cos(phi),
                                                        std::cos(theta),
                                                        std::sin(theta) * std::sin(phi)));
    }
  }
  auto south = static_cast<uint32_t>(m.positions.size());
  m.positions.push_back(centre - glm::vec3(0, radius, 0));
  auto ring = [&](uint32_t b, uint32_t k) { return 1 + (b - 1) * segments + k % segments; };
  for (uint32_t k = 0; k < segments; ++k) {
    m.indices.insert(m.indices.end(), {0, ring(1, k + 1), ring(1, k)});
    for (uint32_t b = 1; b + 1 < bands; ++b) {
      m.indices.insert(m.indices.end(), {ring(b, k), ring(b, k + 1), ring(b + 1, k + 1)});
      m.indices.insert(m.indices.end(), {ring(b, k), ring(b + 1, k + 1), ring(b + 1, k)});
    }
    m.indices.insert(m.indices.end(), {ring(bands - 1, k), ring(bands - 1, k + 1), south});
  }
  return m;
}

TestMesh sliverFan(glm::vec3 centre, glm::vec3 normal, float radius, uint32_t segments) {
  glm::vec3 n = glm::normalize(normal);
  glm::vec3 t = glm::normalize(glm::cross(n, glm::vec3(0.3f, 1.0f, 0.2f)));
  glm::vec3 b = glm::cross(n, t);
  TestMesh m;
  m.positions.push_back(centre);
  for (uint32_t k = 0; k < segments; ++k) {
    float a = 6.28318530718f * float(k) / float(segments);
    m.positions.push_back(centre + radius * (std::cos(a) * t + std::sin(a) * b));
  }
  for (uint32_t k = 0; k < segments; ++k)
    m.indices.insert(m.indices.end(), {0, 1 + k, 1 + (k + 1) % segments});
  return m;
}

Scene sceneOf(const TestMesh& mesh) {
  Scene s;
  for (const glm::vec3& p : mesh.positions) {
    Vertex v;
    v.position = p;
    s.vertices.push_back(v);
    s.bounds.extend(p);
  }
  s.indices = mesh.indices;
  s.triangleMaterials.assign(mesh.indices.size() / 3, 0);
  Material white;
  white.baseColorFactor = glm::vec4(0.8f, 0.8f, 0.8f, 1.0f);
  white.metallicFactor = 0.0f;
  s.materials = {white};
  return s;
}

}  // namespace guidegraph::test
