// glTF extensions as exporters write them, in small files each test builds: meshopt and Draco
// compression (encoded here with the libraries' own encoders), mesh quantization, texture
// transforms, specular-glossiness materials, the extension policy and the announced defaults
// (camera, white environment).

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>
#include <meshoptimizer.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numbers>
#include <tuple>

#include "test_util.h"

namespace guidegraph::test {
namespace {

using nlohmann::json;
using ::testing::AllOf;
using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr int kFloat = 5126, kByte = 5120, kUnsignedByte = 5121, kShort = 5122,
              kUnsignedShort = 5123, kUnsignedInt = 5125;

template <typename F>
std::string errorOf(F&& load) {
  try {
    load();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected guidegraph::Error";
  return {};
}

// A 4 x 4 vertex grid (18 triangles) with bent normals and uvs: enough structure for the
// codecs' predictors, small enough to compare vertex by vertex.
struct GridMesh {
  std::vector<float> positions, normals, uvs;
  std::vector<uint32_t> indices;
  size_t vertexCount() const { return positions.size() / 3; }
};

GridMesh gridMesh() {
  GridMesh g;
  constexpr int n = 4;
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      float px = float(x) * 0.5f, py = float(y) * 0.25f, pz = 0.1f * float((x * y) % 3);
      g.positions.insert(g.positions.end(), {px, py, pz});
      glm::vec3 normal = glm::normalize(glm::vec3(0.1f * float(x), -0.2f * float(y), 1.0f));
      g.normals.insert(g.normals.end(), {normal.x, normal.y, normal.z});
      g.uvs.insert(g.uvs.end(), {float(x) / (n - 1), float(y) / (n - 1)});
    }
  }
  for (int y = 0; y + 1 < n; ++y) {
    for (int x = 0; x + 1 < n; ++x) {
      uint32_t a = uint32_t(y * n + x), b = a + 1, c = a + n, d = c + 1;
      g.indices.insert(g.indices.end(), {a, b, d, a, d, c});
    }
  }
  return g;
}

// The same grid, uncompressed: the reference every compressed file must load as.
std::string plainGrid() {
  GridMesh g = gridMesh();
  GltfBuilder b;
  int pos = b.addFloats(g.positions, "VEC3");
  int nrm = b.addFloats(g.normals, "VEC3");
  int uv = b.addFloats(g.uvs, "VEC2");
  int idx = b.addIndicesU32(g.indices);
  b.doc()["meshes"] = {{{"primitives",
                         {{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                           {"indices", idx}}}}}};
  b.addNode({{"mesh", 0}});
  return b.str();
}

// One triangle corner as loaded: position, normal, uv.
using Corner = std::array<float, 8>;
using Triangle = std::array<Corner, 3>;

Corner cornerOf(const Vertex& v) {
  return {v.position.x, v.position.y, v.position.z, v.normal.x, v.normal.y, v.normal.z, v.u, v.v};
}

// The scene's triangles with their corner data, each rotated to start at its smallest
// corner (keeping the winding) and sorted: equal for equal geometry however a codec has
// reordered vertices and triangles.
std::vector<Triangle> canonicalTriangles(const Scene& scene) {
  std::vector<Triangle> out;
  for (size_t t = 0; t < scene.triangleCount(); ++t) {
    glm::uvec3 tri = scene.triangle(t);
    Triangle corners = {cornerOf(scene.vertices[tri.x]), cornerOf(scene.vertices[tri.y]),
                        cornerOf(scene.vertices[tri.z])};
    auto first = std::min_element(corners.begin(), corners.end());
    std::rotate(corners.begin(), first, corners.end());
    out.push_back(corners);
  }
  std::sort(out.begin(), out.end());
  return out;
}

void expectSameGeometry(const Scene& actual, const Scene& expected, float tolerance) {
  std::vector<Triangle> a = canonicalTriangles(actual), e = canonicalTriangles(expected);
  ASSERT_EQ(a.size(), e.size());
  for (size_t t = 0; t < a.size(); ++t)
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 8; ++k)
        ASSERT_NEAR(a[t][size_t(c)][size_t(k)], e[t][size_t(c)][size_t(k)], tolerance)
            << "triangle " << t << " corner " << c << " component " << k;
}

// --- EXT_meshopt_compression --------------------------------------------------------------------

std::vector<uint8_t> encodeVertices(const void* data, size_t count, size_t stride) {
  std::vector<uint8_t> out(meshopt_encodeVertexBufferBound(count, stride));
  out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), data, count, stride));
  return out;
}

// Builds the grid as gltfpack writes it: every view compressed into buffer 0, the views
// themselves pointing into buffer 1, a fallback buffer with no data.
class MeshoptFile {
 public:
  explicit MeshoptFile(bool filters) {
    GridMesh g = gridMesh();
    size_t n = g.vertexCount();
    json& doc = b_.doc();
    doc["extensionsUsed"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
    doc["extensionsRequired"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
    json attributes;
    attributes["POSITION"] =
        accessor(addView(encodeVertices(g.positions.data(), n, 12), n, 12, "ATTRIBUTES", "NONE"),
                 kFloat, n, "VEC3", false);
    if (filters) {
      // Octahedral normals in 4 signed bytes, exponential uvs: lossy, as gltfpack's -cc.
      std::vector<int8_t> oct(n * 4);
      meshopt_encodeFilterOct(oct.data(), n, 4, 8, normals4(g).data());
      attributes["NORMAL"] =
          accessor(addView(encodeVertices(oct.data(), n, 4), n, 4, "ATTRIBUTES", "OCTAHEDRAL"),
                   kByte, n, "VEC3", true);
      std::vector<uint32_t> exp(n * 2);
      meshopt_encodeFilterExp(exp.data(), n, 8, 15, g.uvs.data());
      attributes["TEXCOORD_0"] =
          accessor(addView(encodeVertices(exp.data(), n, 8), n, 8, "ATTRIBUTES", "EXPONENTIAL"),
                   kFloat, n, "VEC2", false);
    } else {
      attributes["NORMAL"] =
          accessor(addView(encodeVertices(g.normals.data(), n, 12), n, 12, "ATTRIBUTES", "NONE"),
                   kFloat, n, "VEC3", false);
      attributes["TEXCOORD_0"] =
          accessor(addView(encodeVertices(g.uvs.data(), n, 8), n, 8, "ATTRIBUTES", "NONE"), kFloat,
                   n, "VEC2", false);
    }
    std::vector<uint8_t> indexData(meshopt_encodeIndexBufferBound(g.indices.size(), n));
    indexData.resize(meshopt_encodeIndexBuffer(indexData.data(), indexData.size(), g.indices.data(),
                                               g.indices.size()));
    int indices = accessor(addView(indexData, g.indices.size(), 4, "TRIANGLES", "NONE"),
                           kUnsignedInt, g.indices.size(), "SCALAR", false);
    doc["meshes"] = {{{"primitives", {{{"attributes", attributes}, {"indices", indices}}}}}};
    b_.addNode({{"mesh", 0}});
    doc["buffers"] = {{{"byteLength", fallbackBytes_},
                       {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}};
  }

  GltfBuilder& builder() { return b_; }
  json& extensionOfView(int view) {
    return b_.doc()["bufferViews"][size_t(view)]["extensions"]["EXT_meshopt_compression"];
  }

 private:
  static std::vector<float> normals4(const GridMesh& g) {
    std::vector<float> out;
    for (size_t i = 0; i < g.vertexCount(); ++i)
      out.insert(out.end(), {g.normals[3 * i], g.normals[3 * i + 1], g.normals[3 * i + 2], 0.0f});
    return out;
  }

  int addView(const std::vector<uint8_t>& compressed, size_t count, size_t stride,
              const std::string& mode, const std::string& filter) {
    int view = b_.addBufferView(compressed.data(), compressed.size());
    json& v = b_.doc()["bufferViews"][size_t(view)];
    json ext = {{"buffer", 0},
                {"byteOffset", v["byteOffset"]},
                {"byteLength", compressed.size()},
                {"byteStride", stride},
                {"count", count},
                {"mode", mode}};
    if (filter != "NONE") ext["filter"] = filter;
    v = {{"buffer", 1},
         {"byteOffset", fallbackBytes_},
         {"byteLength", count * stride},
         {"extensions", {{"EXT_meshopt_compression", ext}}}};
    if (mode == "ATTRIBUTES") v["byteStride"] = stride;
    fallbackBytes_ += count * stride;
    return view;
  }

  int accessor(int view, int componentType, size_t count, const std::string& type,
               bool normalized) {
    json& accessors = b_.doc()["accessors"];
    accessors.push_back(
        {{"bufferView", view}, {"componentType", componentType}, {"count", count}, {"type", type}});
    if (normalized) accessors.back()["normalized"] = true;
    return int(accessors.size() - 1);
  }

  GltfBuilder b_;
  size_t fallbackBytes_ = 0;
};

TEST(GltfMeshopt, LosslessFileLoadsAsTheUncompressedOriginal) {
  TempDir dir;
  writeFile(dir / "plain.gltf", plainGrid());
  MeshoptFile file(false);
  writeFile(dir / "meshopt.gltf", file.builder().str());
  writeFile(dir / "meshopt.glb", file.builder().glb());
  Scene plain = loadScene(dir / "plain.gltf");
  Scene gltf = loadScene(dir / "meshopt.gltf");
  Scene glb = loadScene(dir / "meshopt.glb");
  ASSERT_EQ(gltf.vertices.size(), plain.vertices.size());
  for (size_t i = 0; i < plain.vertices.size(); ++i) {
    EXPECT_EQ(std::memcmp(&gltf.vertices[i], &plain.vertices[i], sizeof(Vertex)), 0) << i;
    EXPECT_EQ(std::memcmp(&glb.vertices[i], &plain.vertices[i], sizeof(Vertex)), 0) << i;
  }
  // meshopt's index codec keeps the triangle order and winding but may rotate corners.
  expectSameGeometry(gltf, plain, 0.0f);
  expectSameGeometry(glb, plain, 0.0f);
}

TEST(GltfMeshopt, FilteredAttributesDecodeWithinTheirPrecision) {
  TempDir dir;
  writeFile(dir / "plain.gltf", plainGrid());
  writeFile(dir / "filtered.glb", MeshoptFile(true).builder().glb());
  // 8-bit octahedral normals: about 1/127 per component; 15-bit mantissa uvs: far finer.
  expectSameGeometry(loadScene(dir / "filtered.glb"), loadScene(dir / "plain.gltf"), 0.02f);
}

TEST(GltfMeshopt, IndexSequenceMode) {
  TempDir dir;
  GridMesh g = gridMesh();
  MeshoptFile file(false);
  json& doc = file.builder().doc();
  // Replace the TRIANGLES view by an INDICES one of 16-bit indices.
  std::vector<uint16_t> indices16(g.indices.begin(), g.indices.end());
  std::vector<uint8_t> sequence(meshopt_encodeIndexSequenceBound(indices16.size(), 16));
  sequence.resize(meshopt_encodeIndexSequence(sequence.data(), sequence.size(), g.indices.data(),
                                              g.indices.size()));
  int view = file.builder().addBufferView(sequence.data(), sequence.size());
  json& v = doc["bufferViews"][size_t(view)];
  json ext = {{"buffer", 0},     {"byteOffset", v["byteOffset"]}, {"byteLength", sequence.size()},
              {"byteStride", 2}, {"count", indices16.size()},     {"mode", "INDICES"}};
  v = {{"buffer", 1},
       {"byteOffset", 0},
       {"byteLength", indices16.size() * 2},
       {"extensions", {{"EXT_meshopt_compression", ext}}}};
  doc["accessors"].push_back({{"bufferView", view},
                              {"componentType", kUnsignedShort},
                              {"count", indices16.size()},
                              {"type", "SCALAR"}});
  doc["meshes"][0]["primitives"][0]["indices"] = doc["accessors"].size() - 1;
  writeFile(dir / "sequence.gltf", file.builder().str());
  writeFile(dir / "plain.gltf", plainGrid());
  EXPECT_EQ(loadScene(dir / "sequence.gltf").indices, loadScene(dir / "plain.gltf").indices);
}

TEST(GltfMeshopt, MalformedDataIsANamedError) {
  TempDir dir;
  {
    // Cut the compressed positions short: the decoder runs out of bytes.
    MeshoptFile file(false);
    file.extensionOfView(0)["byteLength"] = 5;
    writeFile(dir / "short.gltf", file.builder().str());
    EXPECT_THAT(errorOf([&] { loadScene(dir / "short.gltf"); }),
                AllOf(HasSubstr("short.gltf: bufferViews[0].extensions.EXT_meshopt_compression"),
                      HasSubstr("malformed ATTRIBUTES data")));
  }
  {
    // A huge claimed count from a few bytes is refused before anything is allocated.
    MeshoptFile file(false);
    file.extensionOfView(0)["count"] = 200000000;
    writeFile(dir / "huge.gltf", file.builder().str());
    EXPECT_THAT(errorOf([&] { loadScene(dir / "huge.gltf"); }),
                HasSubstr("more than meshopt can encode in so few bytes"));
  }
  {
    MeshoptFile file(false);
    file.extensionOfView(0)["byteStride"] = 6;
    writeFile(dir / "stride.gltf", file.builder().str());
    EXPECT_THAT(errorOf([&] { loadScene(dir / "stride.gltf"); }),
                HasSubstr("EXT_meshopt_compression.byteStride: 6 is not allowed for ATTRIBUTES "
                          "(expected a multiple of 4, at most 256)"));
  }
  {
    MeshoptFile file(false);
    file.extensionOfView(0)["mode"] = "STRIPS";
    writeFile(dir / "mode.gltf", file.builder().str());
    EXPECT_THAT(errorOf([&] { loadScene(dir / "mode.gltf"); }),
                HasSubstr("EXT_meshopt_compression.mode: expected \"ATTRIBUTES\", \"TRIANGLES\" "
                          "or \"INDICES\", got \"STRIPS\""));
  }
  {
    MeshoptFile file(false);
    file.extensionOfView(0)["byteOffset"] = 1u << 30;
    writeFile(dir / "range.gltf", file.builder().str());
    EXPECT_THAT(errorOf([&] { loadScene(dir / "range.gltf"); }),
                HasSubstr("run past the end of buffer 0"));
  }
  {
    // Byte flips inside the compressed data: an error or different numbers, never a crash.
    MeshoptFile file(false);
    std::string glb = file.builder().glb();
    for (size_t at = glb.size() - 200; at < glb.size(); at += 7) {
      std::string broken = glb;
      broken[at] = char(broken[at] ^ 0x5a);
      writeFile(dir / "flip.glb", broken);
      try {
        loadScene(dir / "flip.glb");
      } catch (const Error& e) {
        EXPECT_THAT(std::string(e.what()), HasSubstr("flip.glb"));
      }
    }
  }
}

// --- KHR_draco_mesh_compression -----------------------------------------------------------------

std::vector<uint8_t> encodeDraco(const GridMesh& g, int positionBits, int* positionId,
                                 int* normalId, int* uvId) {
  draco::TriangleSoupMeshBuilder builder;
  size_t faces = g.indices.size() / 3;
  builder.Start(int(faces));
  int pos = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  int nrm = builder.AddAttribute(draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32);
  int uv = builder.AddAttribute(draco::GeometryAttribute::TEX_COORD, 2, draco::DT_FLOAT32);
  for (size_t f = 0; f < faces; ++f) {
    auto corner = [&](const std::vector<float>& data, int size, int c) {
      return &data[size_t(g.indices[3 * f + size_t(c)]) * size_t(size)];
    };
    const draco::FaceIndex face{static_cast<uint32_t>(f)};
    builder.SetAttributeValuesForFace(pos, face, corner(g.positions, 3, 0),
                                      corner(g.positions, 3, 1), corner(g.positions, 3, 2));
    builder.SetAttributeValuesForFace(nrm, face, corner(g.normals, 3, 0), corner(g.normals, 3, 1),
                                      corner(g.normals, 3, 2));
    builder.SetAttributeValuesForFace(uv, face, corner(g.uvs, 2, 0), corner(g.uvs, 2, 1),
                                      corner(g.uvs, 2, 2));
  }
  std::unique_ptr<draco::Mesh> mesh = builder.Finalize();
  *positionId = int(mesh->attribute(pos)->unique_id());
  *normalId = int(mesh->attribute(nrm)->unique_id());
  *uvId = int(mesh->attribute(uv)->unique_id());
  draco::Encoder encoder;
  if (positionBits > 0) {
    encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, positionBits);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 10);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 12);
  }
  draco::EncoderBuffer out;
  draco::Status status = encoder.EncodeMeshToBuffer(*mesh, &out);
  EXPECT_TRUE(status.ok()) << status.error_msg_string();
  return std::vector<uint8_t>(out.data(), out.data() + out.size());
}

// The grid as a Draco primitive: the accessors carry only type and count, the data is in one
// compressed buffer view.
std::string dracoGrid(int positionBits, std::vector<uint8_t>* compressed = nullptr) {
  GridMesh g = gridMesh();
  int positionId = 0, normalId = 0, uvId = 0;
  std::vector<uint8_t> data = encodeDraco(g, positionBits, &positionId, &normalId, &uvId);
  if (compressed) *compressed = data;
  GltfBuilder b;
  json& doc = b.doc();
  doc["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  doc["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  int view = b.addBufferView(data.data(), data.size());
  auto accessor = [&](int componentType, size_t count, const char* type) {
    doc["accessors"].push_back(
        {{"componentType", componentType}, {"count", count}, {"type", type}});
    return doc["accessors"].size() - 1;
  };
  // Draco may merge or split vertices; a real exporter writes the decoded count.
  draco::Decoder decoder;
  draco::DecoderBuffer input;
  input.Init(reinterpret_cast<const char*>(data.data()), data.size());
  size_t points = decoder.DecodeMeshFromBuffer(&input).value()->num_points();
  json attributes = {{"POSITION", accessor(kFloat, points, "VEC3")},
                     {"NORMAL", accessor(kFloat, points, "VEC3")},
                     {"TEXCOORD_0", accessor(kFloat, points, "VEC2")}};
  size_t indices = accessor(kUnsignedShort, g.indices.size(), "SCALAR");
  doc["meshes"] = {
      {{"primitives",
        {{{"attributes", attributes},
          {"indices", indices},
          {"extensions",
           {{"KHR_draco_mesh_compression",
             {{"bufferView", view},
              {"attributes",
               {{"POSITION", positionId}, {"NORMAL", normalId}, {"TEXCOORD_0", uvId}}}}}}}}}}}};
  b.addNode({{"mesh", 0}});
  return b.str();
}

TEST(GltfDraco, LosslessFileLoadsAsTheUncompressedOriginal) {
  TempDir dir;
  writeFile(dir / "plain.gltf", plainGrid());
  writeFile(dir / "draco.gltf", dracoGrid(0));
  expectSameGeometry(loadScene(dir / "draco.gltf"), loadScene(dir / "plain.gltf"), 0.0f);
}

TEST(GltfDraco, QuantizedFileLoadsWithinItsPrecision) {
  TempDir dir;
  writeFile(dir / "plain.gltf", plainGrid());
  writeFile(dir / "draco14.gltf", dracoGrid(14));
  // 14-bit positions over a 1.5 m grid: 1e-4 m; 10-bit normals, 12-bit uvs.
  expectSameGeometry(loadScene(dir / "draco14.gltf"), loadScene(dir / "plain.gltf"), 0.01f);
}

TEST(GltfDraco, MalformedDataIsANamedError) {
  TempDir dir;
  std::vector<uint8_t> compressed;
  std::string text = dracoGrid(0, &compressed);
  json doc = json::parse(text);
  // Overwrite the compressed bytes with garbage of the same length.
  std::vector<uint8_t> garbage(compressed.size(), 0x5a);
  doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(garbage);
  writeFile(dir / "garbage.gltf", doc.dump());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "garbage.gltf"); }),
              HasSubstr("garbage.gltf: meshes[0].primitives[0].extensions."
                        "KHR_draco_mesh_compression: malformed Draco data in buffer view 0"));

  // A Draco attribute id the mesh does not have.
  doc = json::parse(text);
  doc["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]
     ["NORMAL"] = 17;
  writeFile(dir / "id.gltf", doc.dump());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "id.gltf"); }),
              HasSubstr("attributes.NORMAL: the Draco mesh has no attribute with id 17"));

  // An accessor count that disagrees with the decoded mesh.
  doc = json::parse(text);
  doc["accessors"][0]["count"] = 3;
  writeFile(dir / "count.gltf", doc.dump());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "count.gltf"); }),
              HasSubstr("accessors[0].count: 3 elements, the Draco mesh has"));

  // Truncations at many lengths: an error naming the file, never a crash.
  for (size_t length = 1; length < compressed.size(); length += 5) {
    doc = json::parse(text);
    doc["bufferViews"][0]["byteLength"] = length;
    writeFile(dir / "cut.gltf", doc.dump());
    try {
      loadScene(dir / "cut.gltf");
    } catch (const Error& e) {
      EXPECT_THAT(std::string(e.what()), HasSubstr("cut.gltf"));
    }
  }
}

// --- KHR_mesh_quantization --------------------------------------------------------------------

TEST(GltfQuantization, EveryAllowedComponentTypeDecodes) {
  TempDir dir;
  GltfBuilder b;
  json& doc = b.doc();
  doc["extensionsUsed"] = {"KHR_mesh_quantization"};
  doc["extensionsRequired"] = {"KHR_mesh_quantization"};
  // Positions as exporters quantize them: unsigned shorts, padded to 8 bytes per vertex,
  // scaled back by the node.
  std::vector<uint16_t> positions = {0, 0, 0, 0, 1000, 0, 0, 0, 0, 1000, 0, 0};
  int posView = b.addBufferView(positions.data(), positions.size() * 2);
  doc["bufferViews"][size_t(posView)]["byteStride"] = 8;
  doc["accessors"].push_back(
      {{"bufferView", posView}, {"componentType", kUnsignedShort}, {"count", 3}, {"type", "VEC3"}});
  int pos = int(doc["accessors"].size() - 1);
  auto normalized = [&](int accessor) {
    doc["accessors"][size_t(accessor)]["normalized"] = true;
    return accessor;
  };
  std::vector<int8_t> normals = {0, 0, 127, 0, 0, -128, 0, 127, 0};
  int nrm = normalized(b.addAccessor(normals.data(), normals.size(), kByte, 3, "VEC3"));
  std::vector<uint8_t> uvs8 = {0, 255, 255, 0, 51, 102};
  std::vector<int16_t> uvs16 = {0, 32767, -32767, 0, 16384, 0};
  std::vector<int8_t> positions8 = {-2, 0, 0, 3, 0, 0, 0, 5, 0};
  std::vector<int16_t> positions16 = {-32767, 0, 0, 32767, 0, 0, 0, 32767, 0};
  std::vector<uint8_t> positionsU8 = {0, 0, 0, 255, 0, 0, 0, 255, 0};
  int uv8 = normalized(b.addAccessor(uvs8.data(), uvs8.size(), kUnsignedByte, 3, "VEC2"));
  int uv16 = normalized(b.addAccessor(uvs16.data(), uvs16.size() * 2, kShort, 3, "VEC2"));
  int p8 = b.addAccessor(positions8.data(), positions8.size(), kByte, 3, "VEC3");
  int p16 =
      normalized(b.addAccessor(positions16.data(), positions16.size() * 2, kShort, 3, "VEC3"));
  int pU8 =
      normalized(b.addAccessor(positionsU8.data(), positionsU8.size(), kUnsignedByte, 3, "VEC3"));
  doc["meshes"] = {{{"primitives",
                     {{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv8}}}},
                      {{"attributes", {{"POSITION", p8}, {"TEXCOORD_0", uv16}}}},
                      {{"attributes", {{"POSITION", p16}}}},
                      {{"attributes", {{"POSITION", pU8}}}}}}}};
  b.addNode({{"mesh", 0}, {"scale", {0.001, 0.001, 0.001}}});
  writeFile(dir / "quantized.gltf", b.str());
  Scene s = loadScene(dir / "quantized.gltf");
  ASSERT_EQ(s.triangleCount(), 4u);
  auto corner = [&](size_t t, int c) { return s.vertices[s.triangle(t)[c]]; };
  auto near = [](glm::vec3 a, glm::vec3 b) { return glm::length(a - b) < 1e-5f; };
  // unsigned short positions, not normalized, with stride 8, scaled by the node.
  EXPECT_TRUE(near(corner(0, 1).position, {0.001f * 1000, 0, 0}));
  EXPECT_TRUE(near(corner(0, 2).position, {0, 0.001f * 1000, 0}));
  // normalized bytes: 127 -> 1, -128 -> -1 (clamped).
  EXPECT_TRUE(near(corner(0, 0).normal, {0, 0, 1}));
  EXPECT_TRUE(near(corner(0, 1).normal, {0, 0, -1}));
  // normalized unsigned bytes: 255 -> 1, 51 -> 0.2.
  EXPECT_NEAR(corner(0, 0).v, 1.0f, 1e-6f);
  EXPECT_NEAR(corner(0, 2).u, 0.2f, 1e-6f);
  // signed bytes, not normalized: integers (times the node's scale).
  EXPECT_TRUE(near(corner(1, 2).position, {0, 0.005f, 0}));
  // normalized shorts: -32767 -> -1, 16384 -> 0.50002.
  EXPECT_NEAR(corner(1, 1).u, -1.0f, 1e-6f);
  EXPECT_NEAR(corner(1, 2).u, 16384.0f / 32767.0f, 1e-6f);
  EXPECT_TRUE(near(corner(2, 0).position, {-0.001f, 0, 0}));
  EXPECT_TRUE(near(corner(3, 1).position, {0.001f, 0, 0}));
}

// --- KHR_texture_transform --------------------------------------------------------------------

TEST(GltfTextureTransform, MatchesTheExtensionsMatrix) {
  TextureTransform t;
  t.offset = {0.5f, 0.25f};
  t.rotation = std::numbers::pi_v<float> / 2;
  t.scale = {2.0f, 3.0f};
  // T * R * S with R = [cos sin; -sin cos]: (1, 0) -> (2, 0) -> (0, -2) -> (0.5, -1.75).
  glm::vec2 a = t.apply({1.0f, 0.0f});
  EXPECT_NEAR(a.x, 0.5f, 1e-6f);
  EXPECT_NEAR(a.y, -1.75f, 1e-6f);
  // (0, 1) -> (0, 3) -> (3, 0) -> (3.5, 0.25).
  glm::vec2 b = t.apply({0.0f, 1.0f});
  EXPECT_NEAR(b.x, 3.5f, 1e-6f);
  EXPECT_NEAR(b.y, 0.25f, 1e-6f);
  EXPECT_TRUE(TextureTransform{}.isIdentity());
}

TEST(GltfTextureTransform, IsReadOnEveryTextureOfAMaterial) {
  TempDir dir;
  GltfBuilder b;
  json& doc = b.doc();
  doc["extensionsUsed"] = {"KHR_texture_transform"};
  int pos = b.addFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  int uv = b.addFloats({0, 0, 1, 0, 0, 1}, "VEC2");
  doc["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}}}}}}};
  b.addNode({{"mesh", 0}});
  std::string png = "data:image/png;base64," + base64(encodePng(1, 1, {255, 255, 255, 255}));
  doc["images"] = {{{"uri", png}}};
  doc["textures"] = {{{"source", 0}}};
  auto transformed = [](json info, json transform) {
    info["extensions"] = {{"KHR_texture_transform", transform}};
    return info;
  };
  doc["materials"] = {
      {{"pbrMetallicRoughness",
        {{"baseColorTexture",
          transformed({{"index", 0}}, {{"offset", {0.5, 0.25}}, {"rotation", 0.5}})},
         {"metallicRoughnessTexture", transformed({{"index", 0}}, {{"scale", {2, 4}}})}}},
       {"normalTexture", transformed({{"index", 0}}, {{"offset", {-1, 0}}})},
       {"emissiveTexture",
        transformed({{"index", 0}, {"texCoord", 0}}, {{"scale", {3, 3}}, {"texCoord", 1}})}}};
  doc["meshes"][0]["primitives"][0]["material"] = 0;
  writeFile(dir / "transform.gltf", b.str());
  Scene s = loadScene(dir / "transform.gltf");
  const Material& m = s.materials[0];
  EXPECT_EQ(m.baseColorTexture.transform.offset, glm::vec2(0.5f, 0.25f));
  EXPECT_FLOAT_EQ(m.baseColorTexture.transform.rotation, 0.5f);
  EXPECT_EQ(m.metallicRoughnessTexture.transform.scale, glm::vec2(2.0f, 4.0f));
  EXPECT_EQ(m.normalTexture.transform.offset, glm::vec2(-1.0f, 0.0f));
  EXPECT_EQ(m.emissiveTexture.transform.scale, glm::vec2(3.0f, 3.0f));
  // The extension's texCoord overrides the textureInfo's: set 1, which is not loaded.
  EXPECT_EQ(m.emissiveTexture.texCoord, 1u);
  EXPECT_THAT(s.warnings, Contains(HasSubstr("emissiveTexture: uses TEXCOORD_1")));
  EXPECT_THAT(s.warnings, Not(Contains(HasSubstr("KHR_texture_transform"))));

  doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]
     ["KHR_texture_transform"]["offset"] = {1, "x"};
  writeFile(dir / "bad.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "bad.gltf"); }),
              HasSubstr("bad.gltf: materials[0].pbrMetallicRoughness.baseColorTexture.extensions."
                        "KHR_texture_transform.offset[1]: expected a finite number"));
}

// --- KHR_materials_pbrSpecularGlossiness ---------------------------------------------------

std::string specGlossFile(const std::vector<json>& extensions) {
  GltfBuilder b;
  json& doc = b.doc();
  doc["extensionsUsed"] = {"KHR_materials_pbrSpecularGlossiness"};
  int pos = b.addFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  int uv = b.addFloats({0, 0, 1, 0, 0, 1}, "VEC2");
  json primitives = json::array();
  for (size_t i = 0; i < extensions.size(); ++i) {
    primitives.push_back(
        {{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}}, {"material", i}});
    doc["materials"].push_back(
        {{"extensions", {{"KHR_materials_pbrSpecularGlossiness", extensions[i]}}}});
  }
  doc["meshes"] = {{{"primitives", primitives}}};
  b.addNode({{"mesh", 0}});
  // Texel 0: a dark dielectric specular (sRGB 10), fully glossy; texel 1: white specular,
  // not glossy at all.
  std::string png =
      "data:image/png;base64," + base64(encodePng(2, 1, {10, 10, 10, 255, 255, 255, 255, 0}));
  doc["images"] = {{{"uri", png}}};
  doc["samplers"] = {{{"magFilter", 9728}, {"minFilter", 9728}}};
  doc["textures"] = {{{"source", 0}, {"sampler", 0}}};
  return b.str();
}

TEST(GltfSpecularGlossiness, FactorsConvertToMetallicRoughness) {
  TempDir dir;
  writeFile(dir / "sg.gltf",
            specGlossFile({// A dielectric: specular 0.04 grey, the diffuse stays the base colour.
                           {{"diffuseFactor", {0.5, 0.25, 0.125, 0.75}},
                            {"specularFactor", {0.04, 0.04, 0.04}},
                            {"glossinessFactor", 0.8}},
                           // A metal: black diffuse, coloured specular.
                           {{"diffuseFactor", {0, 0, 0, 1}},
                            {"specularFactor", {0.9, 0.6, 0.3}},
                            {"glossinessFactor", 1.0}}}));
  Scene s = loadScene(dir / "sg.gltf");
  const Material& dielectric = s.materials[0];
  EXPECT_NEAR(dielectric.metallicFactor, 0.0f, 1e-6f);
  EXPECT_NEAR(dielectric.roughnessFactor, 0.2f, 1e-6f);
  EXPECT_NEAR(dielectric.baseColorFactor.r, 0.5f, 1e-5f);
  EXPECT_NEAR(dielectric.baseColorFactor.g, 0.25f, 1e-5f);
  EXPECT_NEAR(dielectric.baseColorFactor.a, 0.75f, 1e-6f);
  const Material& metal = s.materials[1];
  EXPECT_GT(metal.metallicFactor, 0.95f);
  EXPECT_NEAR(metal.roughnessFactor, 0.0f, 1e-6f);
  EXPECT_NEAR(metal.baseColorFactor.r, 0.9f, 0.05f);
  EXPECT_NEAR(metal.baseColorFactor.g, 0.6f, 0.05f);
  EXPECT_NEAR(metal.baseColorFactor.b, 0.3f, 0.05f);
  EXPECT_FALSE(metal.metallicRoughnessTexture.valid());
  EXPECT_THAT(s.warnings, Not(Contains(HasSubstr("extensionsUsed"))));
}

TEST(GltfSpecularGlossiness, TexturesBecomeAMetallicRoughnessTexture) {
  TempDir dir;
  writeFile(dir / "sg.gltf", specGlossFile({{{"diffuseTexture", {{"index", 0}}},
                                             {"specularGlossinessTexture", {{"index", 0}}}}}));
  Scene s = loadScene(dir / "sg.gltf");
  const Material& m = s.materials[0];
  EXPECT_EQ(m.baseColorTexture.texture, 0);
  ASSERT_TRUE(m.metallicRoughnessTexture.valid());
  ASSERT_EQ(m.metallicRoughnessTexture.texture, 1);  // a new texture after the file's
  ASSERT_EQ(s.textures.size(), 2u);
  const SceneTexture& mr = s.textures[1];
  ASSERT_EQ(mr.width, 2u);
  ASSERT_EQ(mr.rgba8.size(), 8u);
  EXPECT_FALSE(mr.srgb);
  // Texel 0: glossy dielectric -> roughness 0, metallic 0.
  EXPECT_EQ(mr.rgba8[1], 0);
  EXPECT_EQ(mr.rgba8[2], 0);
  // Texel 1: rough, white specular -> roughness 1, metallic clearly above 0.
  EXPECT_EQ(mr.rgba8[5], 255);
  EXPECT_GT(mr.rgba8[6], 128);
  EXPECT_FLOAT_EQ(m.metallicFactor, 1.0f);
  EXPECT_FLOAT_EQ(m.roughnessFactor, 1.0f);
}

// --- extension policy ---------------------------------------------------------------------

GltfBuilder litTriangle() {
  GltfBuilder b;
  int pos = b.addFloats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
  b.doc()["meshes"] = {{{"primitives", {{{"attributes", {{"POSITION", pos}}}, {"material", 0}}}}}};
  b.doc()["materials"] = {{{"emissiveFactor", {1, 1, 1}}}};
  b.doc()["cameras"] = {
      {{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.01}}}}};
  b.addNode({{"mesh", 0}});
  b.addNode({{"camera", 0}, {"translation", {0, 0, 3}}});
  return b;
}

TEST(GltfExtensions, RequiredUnsupportedIsANamedError) {
  TempDir dir;
  GltfBuilder b = litTriangle();
  b.doc()["extensionsUsed"] = {"KHR_texture_transform", "EXT_texture_webp"};
  b.doc()["extensionsRequired"] = {"EXT_texture_webp"};
  writeFile(dir / "webp.gltf", b.str());
  EXPECT_THAT(errorOf([&] { loadScene(dir / "webp.gltf"); }),
              AllOf(HasSubstr("webp.gltf: extensionsRequired: unsupported extension "
                              "'EXT_texture_webp'"),
                    HasSubstr("supported: EXT_meshopt_compression, KHR_draco_mesh_compression, "
                              "KHR_lights_punctual")));
}

TEST(GltfExtensions, OptionalUnsupportedIsOneWarningListingThemAll) {
  TempDir dir;
  GltfBuilder b = litTriangle();
  b.doc()["extensionsUsed"] = {"KHR_materials_sheen", "KHR_texture_transform",
                               "KHR_materials_clearcoat", "KHR_materials_specular"};
  writeFile(dir / "used.gltf", b.str());
  Scene s = loadScene(dir / "used.gltf");
  EXPECT_THAT(s.warnings,
              Contains("extensionsUsed: ignored unsupported optional extensions "
                       "KHR_materials_clearcoat, KHR_materials_sheen (the file may look different "
                       "from other viewers)"));
  EXPECT_THAT(s.warnings, Contains(HasSubstr("KHR_materials_specular is read in part")));
  EXPECT_EQ(s.warnings.size(), 2u) << ::testing::PrintToString(s.warnings);
}

// --- defaults, stated aloud ------------------------------------------------------------

TEST(GltfDefaults, AnUnlitFileGetsAWhiteEnvironmentAndAWarning) {
  TempDir dir;
  GltfBuilder b = litTriangle();
  b.doc()["materials"] = {{{"name", "grey"}}};
  writeFile(dir / "dark.gltf", b.str());
  Scene s = loadScene(dir / "dark.gltf");
  ASSERT_TRUE(s.environment);
  EXPECT_FLOAT_EQ(s.environment->intensity, 1.0f);
  ASSERT_FALSE(s.environment->rgb.empty());
  for (float v : s.environment->rgb) EXPECT_EQ(v, 1.0f);
  EXPECT_THAT(s.warnings, Contains(HasSubstr("no light (no emissive material, punctual light, "
                                             "sun or environment): the scene is lit by a "
                                             "neutral white environment of radiance 1")));
  EXPECT_TRUE(detectFeatures(s).envMap);

  // A lit file is left alone.
  writeFile(dir / "lit.gltf", litTriangle().str());
  Scene lit = loadScene(dir / "lit.gltf");
  EXPECT_FALSE(lit.environment);
  EXPECT_TRUE(lit.warnings.empty()) << ::testing::PrintToString(lit.warnings);
}

TEST(GltfDefaults, NoUsableCameraFramesTheBoundsFromOutsideAndWarns) {
  TempDir dir;
  GltfBuilder b = litTriangle();
  // A node named like a camera but without a camera object, as some exporters leave it.
  b.doc()["nodes"][1] = {{"name", "Camera"}, {"translation", {0, 0, 3}}};
  writeFile(dir / "nocam.gltf", b.str());
  Scene s = loadScene(dir / "nocam.gltf");
  EXPECT_THAT(s.warnings, Contains(HasSubstr("no usable camera")));
  EXPECT_THAT(s.warnings, Contains(HasSubstr("frames the bounding box from outside")));
  // From outside the bounding sphere, looking at the centre.
  glm::vec3 centre = s.bounds.center();
  float radius = 0.5f * glm::length(s.bounds.diagonal());
  EXPECT_GT(glm::length(s.camera.position - centre), radius);
  EXPECT_LT(glm::length(s.camera.target - centre), 1e-5f);
}

TEST(GltfDefaults, ASceneDescriptionMaySetBothWithoutWarnings) {
  TempDir dir;
  GltfBuilder b = litTriangle();
  b.doc()["materials"] = {{{"name", "grey"}}};
  b.doc()["nodes"][1] = {{"name", "Camera"}};
  writeFile(dir / "bare.gltf", b.str());
  writeFile(dir / "s.scene.json", R"({
    "gltf": "bare.gltf",
    "sun": { "direction": [0, 1, 0], "radiance": [5, 5, 5] },
    "camera": { "position": [0, 0, 4], "target": [0, 0, 0] }
  })");
  Scene s = loadScene(dir / "s.scene.json");
  EXPECT_TRUE(s.warnings.empty()) << ::testing::PrintToString(s.warnings);
  EXPECT_FALSE(s.environment);
  EXPECT_EQ(s.camera.position, glm::vec3(0, 0, 4));

  // Without them the description gets the same defaults as the bare file, once each.
  writeFile(dir / "plain.scene.json", R"({ "gltf": "bare.gltf" })");
  Scene plain = loadScene(dir / "plain.scene.json");
  EXPECT_EQ(std::count_if(plain.warnings.begin(), plain.warnings.end(),
                          [](const std::string& w) { return w.find("no light") == 0; }),
            1);
  EXPECT_EQ(std::count_if(plain.warnings.begin(), plain.warnings.end(),
                          [](const std::string& w) { return w.find("no usable camera") == 0; }),
            1);
}

}  // namespace
}  // namespace guidegraph::test
