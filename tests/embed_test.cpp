// Embedding (docs/embedding.md): a Device adopting a host's handles, imports in graph JSON and
// through the API, recording into the host's command buffers with frames in flight, a host
// G-buffer standing in for the GBuffer pass, and the installed CMake package.
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include "guidegraph/gpu_scene.h"
#include "guidegraph/image_io.h"
#include "guidegraph/resource.h"
#include "test_common.h"

namespace guidegraph::test {
namespace {

using ::testing::HasSubstr;

// A host-owned image with its own memory, wrapped in a Texture for readTexture/writeTexture.
struct HostTexture {
  Device& device;
  Texture texture;
  VkDeviceMemory memory = VK_NULL_HANDLE;

  HostTexture(Device& d, Format format, uint32_t w, uint32_t h, VkImageUsageFlags usage)
      : device(d) {
    texture.name = "host";
    texture.format = format;
    texture.width = w;
    texture.height = h;
    texture.usage = usage | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = toVkFormat(format);
    info.extent = {w, h, 1};
    info.mipLevels = info.arrayLayers = 1;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.usage = texture.usage;
    vkCheck(vkCreateImage(d.handle(), &info, nullptr, &texture.image), "image");
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(d.handle(), texture.image, &req);
    memory = d.allocate(req, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    vkBindImageMemory(d.handle(), texture.image, memory, 0);
    VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view.image = texture.image;
    view.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view.format = info.format;
    view.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCheck(vkCreateImageView(d.handle(), &view, nullptr, &texture.view), "view");
  }
  ~HostTexture() {
    vkDeviceWaitIdle(device.handle());
    vkDestroyImageView(device.handle(), texture.view, nullptr);
    vkDestroyImage(device.handle(), texture.image, nullptr);
    vkFreeMemory(device.handle(), memory, nullptr);
  }
  // Bound with the state it is in now; the graph leaves it in that state again.
  ExternalTexture external() const {
    ExternalTexture e;
    e.image = texture.image;
    e.view = texture.view;
    e.format = texture.format;
    e.width = texture.width;
    e.height = texture.height;
    e.usage = texture.usage;
    e.entry = texture.state;
    if (e.entry.layout == VK_IMAGE_LAYOUT_UNDEFINED) e.entry.stage = VK_PIPELINE_STAGE_2_NONE;
    e.exit = transferSource();
    return e;
  }
};

// The host's side of a frame loop: command buffers and fences of its own pool.
struct HostFrames {
  Device& device;
  VkCommandPool pool = VK_NULL_HANDLE;
  std::vector<VkCommandBuffer> cmds;
  std::vector<VkFence> fences;
  uint64_t frame = 0;

  HostFrames(Device& d, uint32_t inFlight) : device(d), cmds(inFlight), fences(inFlight) {
    VkCommandPoolCreateInfo info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    info.queueFamilyIndex = d.queueFamily();
    vkCheck(vkCreateCommandPool(d.handle(), &info, nullptr, &pool), "pool");
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = pool;
    alloc.commandBufferCount = inFlight;
    vkCheck(vkAllocateCommandBuffers(d.handle(), &alloc, cmds.data()), "cmds");
    for (VkFence& f : fences) {
      VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
      fi.flags = VK_FENCE_CREATE_SIGNALED_BIT;
      vkCheck(vkCreateFence(d.handle(), &fi, nullptr, &f), "fence");
    }
  }
  ~HostFrames() {
    vkDeviceWaitIdle(device.handle());
    for (VkFence f : fences) vkDestroyFence(device.handle(), f, nullptr);
    vkDestroyCommandPool(device.handle(), pool, nullptr);
  }
  // Waits only for the frame that used this slot, records with `record`, submits.
  template <typename F>
  void frameOf(F&& record) {
    size_t slot = size_t(frame++ % cmds.size());
    vkWaitForFences(device.handle(), 1, &fences[slot], VK_TRUE, UINT64_MAX);
    vkResetFences(device.handle(), 1, &fences[slot]);
    vkResetCommandBuffer(cmds[slot], 0);
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    vkBeginCommandBuffer(cmds[slot], &begin);
    record(cmds[slot]);
    vkEndCommandBuffer(cmds[slot]);
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmds[slot];
    vkCheck(vkQueueSubmit(device.queue(), 1, &submit, fences[slot]), "submit");
  }
  void waitIdle() { vkDeviceWaitIdle(device.handle()); }
};

ExternalDevice externalOf(Device& d, const void* features = nullptr) {
  ExternalDevice e;
  e.instance = d.instance();
  e.physicalDevice = d.physicalDevice();
  e.device = d.handle();
  e.queue = d.queue();
  e.queueFamily = d.queueFamily();
  e.enabledFeatures = features;
  return e;
}

class Embed : public GraphTest {};

const char* kToneMapImports = R"({
  "imports": { "src": { "format": "rgba32f" }, "target": { "format": "rgba8" } },
  "passes": { "tonemap": { "type": "ToneMap", "params": { "operator": "linear", "srgb": false } } },
  "edges": [ ["imports.src", "tonemap.input"], ["tonemap.output", "imports.target"] ]
})";

std::vector<float> gradient(uint32_t w, uint32_t h) {
  std::vector<float> texels;
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) {
      texels.insert(texels.end(), {float(x) / float(w), float(y) / float(h), 0.25f, 1.0f});
    }
  }
  return texels;
}

TEST_F(Embed, AdoptedDeviceRunsGraphsAndDestroysNothingOfTheHosts) {
  // A host device of its own, created with the features guidegraph asks for.
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.apiVersion = VK_API_VERSION_1_3;
  const char* layer = "VK_LAYER_KHRONOS_validation";
  const char* extension = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
  VkInstanceCreateInfo ii{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ii.pApplicationInfo = &app;
  ii.enabledLayerCount = 1;
  ii.ppEnabledLayerNames = &layer;
  ii.enabledExtensionCount = 1;
  ii.ppEnabledExtensionNames = &extension;
  VkInstance instance;
  ASSERT_EQ(vkCreateInstance(&ii, nullptr, &instance), VK_SUCCESS);
  VkPhysicalDeviceProperties wanted;
  vkGetPhysicalDeviceProperties(device.physicalDevice(), &wanted);
  uint32_t count = 0;
  vkEnumeratePhysicalDevices(instance, &count, nullptr);
  std::vector<VkPhysicalDevice> all(count);
  vkEnumeratePhysicalDevices(instance, &count, all.data());
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  for (VkPhysicalDevice p : all) {
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(p, &props);
    if (std::string(props.deviceName) == wanted.deviceName) physical = p;
  }
  ASSERT_NE(physical, VK_NULL_HANDLE);
  DeviceFeatures features(physical);
  ASSERT_EQ(features.missing(), "");
  float priority = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = device.queueFamily();
  qi.queueCount = 1;
  qi.pQueuePriorities = &priority;
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.pNext = features.chain();
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  VkDevice vkDevice;
  ASSERT_EQ(vkCreateDevice(physical, &di, nullptr, &vkDevice), VK_SUCCESS);
  VkQueue queue;
  vkGetDeviceQueue(vkDevice, device.queueFamily(), 0, &queue);

  {
    DeviceOptions options;
    options.validation = true;
    Device adopted({instance, physical, vkDevice, queue, device.queueFamily(), features.chain()},
                   options);
    EXPECT_FALSE(adopted.ownsHandles());
    EXPECT_EQ(adopted.supportsFloat64(), features.features2.features.shaderFloat64 == VK_TRUE);
    auto cache = tempDir("embed-cache");
    ShaderLibrary library({sourceDir() / "passes"}, cache);
    GraphOptions go;
    go.width = go.height = 8;
    Graph graph(adopted, registry, library,
                GraphDesc::parse(R"({"passes": {"s": {"type": "TestPattern"}},
                                    "outputs": ["s.color"]})",
                                 "adopted.json"),
                go);
    graph.execute();
    std::vector<float> texels = readTexture(adopted, graph.texture("s.color"));
    EXPECT_GT(texels[4 * 7], 0.0f);
    for (const auto& m : adopted.validationMessages()) ADD_FAILURE() << m.text;
  }
  // The host's device and instance outlive guidegraph's Device.
  VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bi.size = 64;
  bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer buffer;
  EXPECT_EQ(vkCreateBuffer(vkDevice, &bi, nullptr, &buffer), VK_SUCCESS);
  vkDestroyBuffer(vkDevice, buffer, nullptr);
  EXPECT_EQ(vkDeviceWaitIdle(vkDevice), VK_SUCCESS);
  vkDestroyDevice(vkDevice, nullptr);
  vkDestroyInstance(instance, nullptr);
}

TEST_F(Embed, AdoptionRejectsMissingFeaturesAndBadQueues) {
  VkPhysicalDeviceVulkan13Features v13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  v13.dynamicRendering = VK_TRUE;  // but no synchronization2
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.pNext = &v13;
  try {
    Device d(externalOf(device, &f2));
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("created without synchronization2, which guidegraph needs"));
  }
  ExternalDevice bad = externalOf(device);
  bad.queueFamily = 99;
  try {
    Device d(bad);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("queue family 99 of"));
    EXPECT_THAT(e.what(), HasSubstr("does not exist"));
  }
  bad = externalOf(device);
  bad.device = VK_NULL_HANDLE;
  try {
    Device d(bad);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("must all be set (got no device"));
  }
}

TEST_F(Embed, ImportErrorsNameTheFileAndPath) {
  auto parseError = [](const std::string& json) -> std::string {
    try {
      GraphDesc::parse(json, "g.json");
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  const std::string passes = R"("passes": {"t": {"type": "ToneMap"}}, "outputs": ["t.output"])";
  EXPECT_EQ(parseError("{" + passes + R"(, "imports": {"a": {"format": "rgb"}}})"),
            "g.json: imports.a.format: expected a format name (rgba32f, rgba16f, rg32f, rg16f, "
            "r32f, r16f, rgba8, r32ui, rg32ui, rgba32ui, d32f), got \"rgb\"");
  EXPECT_EQ(
      parseError("{" + passes + R"(, "imports": {"a": {}}})"),
      "g.json: imports.a.format: missing (a texture import needs a format, e.g. \"rgba32f\")");
  EXPECT_EQ(parseError("{" + passes + R"(, "imports": {"a": {"format": "r32f", "size": 1}}})"),
            "g.json: imports.a.size: unknown field (expected one of kind, format, scale, "
            "description)");
  EXPECT_EQ(
      parseError("{" + passes + R"(, "imports": {"a": {"kind": "buffer", "format": "r32f"}}})"),
      "g.json: imports.a.format: a buffer import has no format");
  EXPECT_EQ(
      parseError(R"({"passes": {"imports": {"type": "ToneMap"}}, "outputs": ["imports.output"]})"),
      "g.json: passes.imports: 'imports' is reserved: edges name imported resources "
      "\"imports.<name>\"");

  EXPECT_EQ(compileError(R"({"passes": {"t": {"type": "ToneMap"}},
      "edges": [["imports.colour", "t.input"]], "outputs": ["t.output"]})",
                         "g.json"),
            "g.json: edges[0][0]: no import named 'colour' (the graph declares no imports)");
  EXPECT_EQ(compileError(R"({"imports": {"color": {"format": "rgba32f"}},
      "passes": {"t": {"type": "ToneMap"}},
      "edges": [["imports.colour", "t.input"]], "outputs": ["t.output"]})",
                         "g.json"),
            "g.json: edges[0][0]: no import named 'colour' (imports are: color)");
  EXPECT_EQ(compileError(R"({"imports": {"c": {"format": "rgba32f"}},
      "passes": {"t": {"type": "ToneMap"}},
      "edges": [["imports.c", "t.input"]], "history": [["t.output", "imports.c"]],
      "outputs": ["t.output"]})",
                         "g.json"),
            "g.json: history[0]: a history edge cannot write an import; use an edge");
  EXPECT_EQ(compileError(R"({"imports": {"c": {"format": "rgba32f"}},
      "passes": {"t": {"type": "ToneMap"}},
      "edges": [["t.output", "imports.c"]]})",
                         "g.json"),
            "g.json: edges[0]: format mismatch: 't.output' is rgba8 but import 'c' is rgba32f");
  EXPECT_EQ(compileError(R"({"imports": {"c": {"format": "rgba8"}},
      "passes": {"t": {"type": "ToneMap"}, "u": {"type": "ToneMap"}},
      "edges": [["imports.c", "t.input"], ["u.output", "imports.c"]], "outputs": ["t.output"]})",
                         "g.json"),
            "g.json: edges[1]: 'imports.c' is read by edges[0]; an import is either read by "
            "passes or written by one");
  EXPECT_EQ(compileError(R"({"imports": {"c": {"format": "rgba32f", "scale": 0.5}},
      "passes": {"t": {"type": "ToneMap"}},
      "edges": [["imports.c", "t.input"]], "outputs": ["t.output"]})",
                         "g.json"),
            "g.json: edges[0]: size mismatch: 'imports.c' is 0.5x the frame size but 't.input' "
            "expects 1x the frame size");
}

TEST_F(Embed, BindAndRecordErrors) {
  auto graph = makeGraph(kToneMapImports, 8, 4, "g.json");
  HostTexture src(device, Format::RGBA32F, 8, 4, VK_IMAGE_USAGE_STORAGE_BIT);
  HostTexture small(device, Format::RGBA32F, 4, 4, VK_IMAGE_USAGE_STORAGE_BIT);
  HostTexture target(device, Format::RGBA8Unorm, 8, 4, VK_IMAGE_USAGE_STORAGE_BIT);
  auto error = [&](auto&& f) -> std::string {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error([&] { graph->execute(); }),
            "g.json: import 'src' is not bound (call Graph::bindImport before record or execute)");
  EXPECT_EQ(error([&] { graph->bindImport("source", src.external()); }),
            "g.json: import 'source': no such import (imports are: src, target)");
  EXPECT_EQ(error([&] { graph->bindImport("src", target.external()); }),
            "g.json: import 'src': declared rgba32f but the bound image is rgba8");
  EXPECT_EQ(error([&] { graph->bindImport("src", small.external()); }),
            "g.json: import 'src': expected 8x4 (the graph's frame size) but the bound image is "
            "4x4");
  ExternalTexture noStorage = src.external();
  noStorage.usage = VK_IMAGE_USAGE_SAMPLED_BIT;
  EXPECT_EQ(error([&] { graph->bindImport("src", noStorage); }),
            "g.json: import 'src': the image lacks the usage its ports need: STORAGE");
  EXPECT_EQ(error([&] { graph->bindImport("src", ExternalBuffer{}); }),
            "g.json: import 'src': is a texture import; bind an ExternalTexture");
}

TEST_F(Embed, ReadsTheHostsImageAndWritesTheHostsTarget) {
  auto graph = makeGraph(kToneMapImports, 8, 4, "g.json");
  EXPECT_EQ(graph->executionOrder(), std::vector<std::string>{"tonemap"});
  HostTexture src(device, Format::RGBA32F, 8, 4, VK_IMAGE_USAGE_STORAGE_BIT);
  HostTexture target(device, Format::RGBA8Unorm, 8, 4, VK_IMAGE_USAGE_STORAGE_BIT);
  std::vector<float> input = gradient(8, 4);
  writeTexture(device, src.texture, input);
  graph->bindImport("src", src.external());
  graph->bindImport("target", target.external());
  HostFrames frames(device, 1);
  frames.frameOf([&](VkCommandBuffer cmd) { graph->record(cmd); });
  frames.waitIdle();
  // The graph left both images in their exit state (transfer source).
  src.texture.state = transferSource();
  target.texture.state = transferSource();
  std::vector<float> out = readTexture(device, target.texture);
  ASSERT_EQ(out.size(), input.size());
  for (size_t i = 0; i < out.size(); i += 4) {
    for (size_t c = 0; c < 3; ++c) EXPECT_NEAR(out[i + c], input[i + c], 0.51 / 255.0) << i;
  }
  // Graph::texture names the host's images too.
  EXPECT_EQ(graph->texture("imports.target").image, target.texture.image);
  EXPECT_EQ(graph->texture("tonemap.output").image, target.texture.image);
}

// Accumulate over frames recorded two at a time in flight equals execute()'s result.
TEST_F(Embed, FramesInFlightMatchBlockingExecution) {
  const char* json = R"({
    "passes": { "s": { "type": "TestPattern", "params": { "pattern": "noise" } },
                "a": { "type": "Accumulate" } },
    "edges": [ ["s.color", "a.input"] ],
    "outputs": ["a.output"]
  })";
  auto blocking = makeGraph(json, 16, 8);
  for (int i = 0; i < 6; ++i) blocking->execute();
  std::vector<float> expected = readTexture(device, blocking->texture("a.output"));

  DeviceOptions options;
  options.framesInFlight = 2;
  Device twoInFlight(externalOf(device), options);
  EXPECT_EQ(twoInFlight.framesInFlight(), 2u);
  GraphOptions go;
  go.width = 16;
  go.height = 8;
  Graph graph(twoInFlight, registry, *shaders, GraphDesc::parse(json, "inflight.json"), go);
  HostFrames frames(twoInFlight, 2);
  for (int i = 0; i < 6; ++i) frames.frameOf([&](VkCommandBuffer cmd) { graph.record(cmd); });
  frames.waitIdle();
  EXPECT_EQ(graph.frameIndex(), 6u);
  EXPECT_EQ(readTexture(twoInFlight, graph.texture("a.output")), expected);
  if (twoInFlight.timestampPeriodNs() > 0) {
    EXPECT_EQ(graph.lastTimings().size(), 2u);  // frame 4's, read back while recording frame 6
  }
}

TEST_F(Embed, ResizeAndSetParamRebuildWhatTheyMust) {
  auto graph = makeGraph(R"({"passes": {"s": {"type": "TestPattern"},
      "t": {"type": "ToneMap"}}, "edges": [["s.color", "t.input"]], "outputs": ["t.output"]})");
  graph->execute();
  graph->resize(24, 12);
  EXPECT_EQ(graph->width(), 24u);
  EXPECT_EQ(graph->texture("t.output").width, 24u);
  graph->execute();
  EXPECT_FALSE(graph->setParam("t", "exposure", 1.5));
  EXPECT_FLOAT_EQ(graph->pass("t").params().getFloat("exposure"), 1.5f);
  EXPECT_THAT(
      [&] { graph->setParam("t", "exposure", 99.0); },
      ::testing::ThrowsMessage<Error>(HasSubstr("passes.t.params.exposure: expected a number")));
  graph->execute();
}

// The CLI's stock graph with its GBuffer pass replaced by imports fed from another graph's
// GBuffer renders exactly what the stock graph renders.
void replaceAndCompare(GraphTest& test, Device& device, PassRegistry& registry,
                       ShaderLibrary& shaders, const std::filesystem::path& graphFile) {
  (void)test;
  auto scene = std::make_shared<Scene>(
      loadScene(sourceDir() / "samples" / "scenes" / "cornell-box.scene.json"));
  GpuScene gpuScene(device, scene);
  GraphOptions options;
  options.width = 32;
  options.height = 24;
  options.scene = &gpuScene;
  const std::array<std::pair<std::string, Format>, 8> channels = {{
      {"posW", Format::RGBA32F},
      {"normW", Format::RGBA32F},
      {"faceNormalW", Format::RGBA32F},
      {"baseColor", Format::RGBA16F},
      {"specRough", Format::RGBA16F},
      {"emissive", Format::RGBA16F},
      {"mvec", Format::RG32F},
      {"linearZ", Format::RG32F},
  }};
  GraphDesc stockDesc = GraphDesc::load(graphFile);
  Graph stock(device, registry, shaders, stockDesc, options);

  std::string gbufferJson = R"({"passes": {"gbuffer": {"type": "GBuffer"}}, "outputs": [)";
  for (size_t i = 0; i < channels.size(); ++i)
    gbufferJson += (i ? ", \"gbuffer." : "\"gbuffer.") + channels[i].first + "\"";
  Graph host(device, registry, shaders, GraphDesc::parse(gbufferJson + "]}", "host.json"), options);

  GraphDesc embeddedDesc = stockDesc;
  embeddedDesc.replacePassWithImports(
      "gbuffer", std::vector<std::pair<std::string, Format>>(channels.begin(), channels.end()));
  Graph embedded(device, registry, shaders, embeddedDesc, options);
  EXPECT_EQ(embedded.executionOrder().front(), stock.executionOrder()[1]);

  for (int frame = 0; frame < 3; ++frame) {
    host.execute();
    for (const auto& [name, format] : channels) {
      Texture& t = host.texture("gbuffer." + name);
      ExternalTexture e;
      e.image = t.image;
      e.view = t.view;
      e.format = format;
      e.width = t.width;
      e.height = t.height;
      e.usage = t.usage;
      e.entry = e.exit = t.state;  // hand them back as the host graph left them
      embedded.bindImport(name, e);
    }
    embedded.execute();
    stock.execute();
    EXPECT_EQ(readTexture(device, embedded.texture("trace.color")),
              readTexture(device, stock.texture("trace.color")))
        << graphFile << " frame " << frame;
  }
}

TEST_F(Embed, HostGBufferImportsMatchTheGBufferPass) {
  replaceAndCompare(*this, device, registry, *shaders, sourceDir() / "graphs" / "pt.json");
}

// pg.json reads last frame's G-buffer through history edges: the graph copies the imports.
TEST_F(Embed, HostGBufferImportsMatchInTheGuidedGraph) {
  auto pg = sourceDir() / "graphs" / "pg.json";
  if (!std::filesystem::exists(pg)) GTEST_SKIP() << "graphs/pg.json not written yet";
  replaceAndCompare(*this, device, registry, *shaders, pg);
}

#if defined(GUIDEGRAPH_TEST_BINARY_DIR) && defined(GUIDEGRAPH_TEST_CMAKE)
// cmake --install into a temporary prefix, then samples/host-embed configured with
// find_package(guidegraph) against it, built, and run on lavapipe with validation.
TEST(EmbedInstall, HostSampleBuildsAndRendersFromTheInstalledPackage) {
  auto dir = tempDir("embed-install");
  auto prefix = dir / "prefix", build = dir / "host-build", out = dir / "out" / "frame";
  std::filesystem::create_directories(out.parent_path());
  auto run = [&](const std::string& command) {
    std::string logged = command + " > " + (dir / "log.txt").string() + " 2>&1";
    int rc = std::system(logged.c_str());
    std::ifstream log(dir / "log.txt");
    std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    EXPECT_EQ(rc, 0) << command << "\n" << text;
    return rc == 0;
  };
  std::string cmake = GUIDEGRAPH_TEST_CMAKE;
  ASSERT_TRUE(
      run(cmake + " --install " + GUIDEGRAPH_TEST_BINARY_DIR + " --prefix " + prefix.string()));
  EXPECT_TRUE(std::filesystem::exists(prefix / "lib" / "cmake" / "guidegraph" /
                                      "guidegraphConfigVersion.cmake"));
  EXPECT_TRUE(std::filesystem::exists(prefix / "lib" / "guidegraph" / "plugins" / "ToneMap.so"));
  EXPECT_TRUE(std::filesystem::exists(prefix / "share" / "guidegraph" / "shaders" / "common" /
                                      "frame.glsl"));
  EXPECT_FALSE(std::filesystem::exists(prefix / "include" / "guidegraph" / "paths.h"));
  ASSERT_TRUE(run(cmake + " -G Ninja -S " + (sourceDir() / "samples" / "host-embed").string() +
                  " -B " + build.string() + " -DCMAKE_PREFIX_PATH=" + prefix.string()));
  ASSERT_TRUE(run(cmake + " --build " + build.string()));
  auto graph = sourceDir() / "graphs" / "pg.json";
  if (!std::filesystem::exists(graph)) graph = sourceDir() / "graphs" / "pt.json";
  // Run outside the source tree's plugin and shader folders: only the installed tree helps.
  ASSERT_TRUE(run("cd " + dir.string() + " && env -u GUIDEGRAPH_PLUGIN_PATH -u " +
                  "GUIDEGRAPH_SHADER_PATH GUIDEGRAPH_DEVICE=lavapipe GUIDEGRAPH_CACHE_DIR=" +
                  (dir / "cache").string() + " " + (build / "host-embed").string() + " --scene " +
                  (sourceDir() / "samples" / "scenes" / "cornell-box.scene.json").string() +
                  " --graph " + graph.string() + " --frames 6 --width 64 --height 48 --out " +
                  out.string() + " --validate --check"));
  Image hdr = loadImage(out.string() + ".exr");
  Image png = loadImage(out.string() + ".png");
  ASSERT_EQ(hdr.width, 64u);
  double sum = 0.0, displaySum = 0.0;
  for (float v : hdr.pixels) {
    ASSERT_TRUE(std::isfinite(v));
    sum += v;
  }
  for (float v : png.pixels) displaySum += v;
  EXPECT_GT(sum / double(hdr.pixels.size()), 1e-3);
  EXPECT_GT(displaySum / double(png.pixels.size()), 0.02);

  // The host's graph tests, registered by guidegraph_add_graph_test from the installed package
  // (one ctest test per case of samples/host-embed/tests/manifest.json), run with the installed
  // command.
  std::string ctest = (std::filesystem::path(cmake).parent_path() / "ctest").string();
  ASSERT_TRUE(run(ctest + " --test-dir " + build.string() + " -N"));  // into log.txt
  std::ifstream list(dir / "log.txt");
  std::string tests((std::istreambuf_iterator<char>(list)), std::istreambuf_iterator<char>());
  EXPECT_THAT(tests, ::testing::HasSubstr("host_graphs.post-tonemap"));
  EXPECT_THAT(tests, ::testing::HasSubstr("host_graphs.post-accumulate"));
  EXPECT_THAT(tests, ::testing::HasSubstr("Total Tests: 2"));
  EXPECT_TRUE(run("cd " + dir.string() + " && env -u GUIDEGRAPH_PLUGIN_PATH -u " +
                  "GUIDEGRAPH_SHADER_PATH GUIDEGRAPH_DEVICE=lavapipe GUIDEGRAPH_CACHE_DIR=" +
                  (dir / "cache").string() + " " + ctest + " --test-dir " + build.string() +
                  " --output-on-failure"));
}
#endif

}  // namespace
}  // namespace guidegraph::test
