// guidegraph's interactive viewer (docs/viewer.md): a GLFW window with a Vulkan swapchain that
// presents any marked output of a running graph, with a Dear ImGui panel for outputs, pass
// parameters, timings and graphs, and fly / orbit / path cameras.
//
// The viewer is itself a host of the embedding API (docs/embedding.md): it creates the Vulkan
// instance with GLFW's surface extensions and the device with a swapchain, lets guidegraph
// adopt them, and records each graph frame into its own command buffers with two frames in
// flight. Every UI action is a public member function, so tests drive the same code paths.
#pragma once

#include <chrono>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "GuideDebug/guide_probe.h"
#include "guidegraph/graph.h"
#include "guidegraph/scene.h"
#include "viewer_camera.h"

struct GLFWwindow;

namespace guidegraph {

class Device;
class GpuScene;
class PassRegistry;
class ShaderLibrary;

namespace viewer {

struct ViewerOptions {
  std::filesystem::path scene;
  std::filesystem::path graph;
  uint32_t width = 960;
  uint32_t height = 540;
  bool validation = false;
  bool ui = true;            // draw the ImGui panel
  bool vsync = false;        // FIFO presentation; otherwise the fastest mode the surface has
  float renderScale = 1.0f;  // the graphs' size over the window's, 0.25 to 1
  std::filesystem::path splitGraph;  // non-empty: start in split view with this graph on the right
};

// A graph's marked outputs the viewer can show: float and unorm textures, not depth.
std::vector<std::string> displayableOutputsOf(Graph& graph);

class Viewer {
 public:
  static constexpr float kMinRenderScale = 0.25f;
  static constexpr uint32_t kFramesInFlight = 2;
  explicit Viewer(const ViewerOptions& options);
  ~Viewer();
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  // Polls events, applies input, renders one graph frame and presents it. Returns false once
  // the window was asked to close.
  bool frame();
  // Runs frame() until the window closes.
  void run();

  // ---- UI actions: the panel and the keys call exactly these.
  // Displays one of the graph's marked outputs ("pass.port"); throws for anything else.
  void selectOutput(const std::string& passDotPort);
  // Sets a pass parameter (Graph::setParam); restarts accumulation and history.
  void setParam(const std::string& pass, const std::string& param, const Json& value);
  // Restarts accumulation and history (Graph::reset).
  void resetAccumulation();
  // Replaces the running graph; keeps the camera and, if the new graph has it, the output.
  void switchGraph(const std::filesystem::path& graph);
  // The graph and swapchain take this size (the window's framebuffer-size callback calls it).
  void resize(uint32_t width, uint32_t height);
  // Asks the window system for a new window size; the framebuffer-size callback then resizes
  // at the next frame(), as when the user drags the window's border.
  void requestWindowSize(uint32_t width, uint32_t height);
  void setCameraMode(CameraMode mode);
  void setCameraSpeed(float metresPerSecond) { controller_.speed = metresPerSecond; }
  void setCamera(const Camera& camera);
  // Writes the displayed output as <stem>.exr (linear floats) and <stem>.png.
  void screenshot(const std::filesystem::path& stem);
  // Copies the next presented image (the displayed output as the window shows it, without the
  // panel) to the host: RGBA floats in [0, 1], rows top first. Renders one frame.
  std::vector<float> capturePresented();
  void setUiVisible(bool visible) { ui_ = visible; }

  // ---- Render scale: the graphs render at this fraction of the window's size (clamped to
  // 0.25 to 1) and are scaled up to it, so that a software device stays interactive.
  void setRenderScale(float scale);
  float renderScale() const { return renderScale_; }
  // The graphs' size for the current window and scale.
  uint32_t renderWidth() const;
  uint32_t renderHeight() const;

  // ---- Split view: a second graph on the same camera, the main graph left of a draggable
  // divider and this one right of it (PT | PG). Both render every frame.
  void setSplit(const std::filesystem::path& graph);
  void clearSplit();
  // The divider's place as a fraction of the width (clamped to [0, 1]).
  void setSplitPosition(float position);
  float splitPosition() const { return splitPosition_; }
  Graph* splitGraph() { return split_.get(); }
  const std::filesystem::path& splitGraphFile() const { return splitFile_; }
  // The split graph's output on the right; by default the one displayed on the left.
  void selectSplitOutput(const std::string& passDotPort);
  const std::string& splitOutput() const { return splitDisplayed_; }

  // ---- Guide inspector (needs a GuideDebug pass, as in graphs/pg_debug.json). Inspects a
  // pixel of the graph's image (render-size coordinates); from the next frame on,
  // inspection() holds what the guide learned there. Ctrl + left click in the window does
  // the same at the cursor.
  void inspectPixel(int x, int y);
  void stopInspecting();
  const std::optional<GuideProbe>& inspection() const { return inspection_; }
  // The graph's GuideDebug pass ("" when it has none).
  std::string guideDebugPass() const;
  // The graph pixel under a window position (framebuffer pixels), as the inspector uses it.
  std::pair<int, int> graphPixelAt(double windowX, double windowY) const;

  // ---- State.
  Graph& graph() { return *graph_; }
  Device& device() { return *device_; }
  const std::string& displayedOutput() const { return displayed_; }
  // Marked outputs that can be displayed (float and unorm textures).
  std::vector<std::string> displayableOutputs();
  // The stock graphs found beside the starting graph: pt, pg, pt_svgf, pg_svgf.
  const std::vector<std::filesystem::path>& availableGraphs() const { return graphs_; }
  const std::filesystem::path& graphFile() const { return graphFile_; }
  uint64_t framesPresented() const { return presented_; }
  CameraMode cameraMode() const { return controller_.mode; }
  const Camera& camera() const { return camera_; }
  // Wall-clock time between the last two presented frames and its running average.
  double cpuFrameMs() const { return cpuFrameMs_; }
  double averageFrameMs() const { return averageFrameMs_; }
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  GLFWwindow* window() const { return window_; }

 private:
  struct Vulkan;  // viewer_window.h
  void createWindow();
  void createVulkan();
  void createSwapchain();
  void destroySwapchain();
  void createUi();
  void loadGraph(const std::filesystem::path& file);
  void drawUi();
  void drawInspector();
  // Runs a UI action between frames, never while the panel still refers to the old graph.
  void defer(std::function<void()> action);
  void pointerInput();
  void updateCamera(float seconds);
  std::unique_ptr<Graph> makeGraph(const std::filesystem::path& file);
  void readInspection();
  void waitIdle();
  void record(uint32_t imageIndex, bool capture);
  void recordCaptureCopy(uint32_t imageIndex);

  // Members are destroyed in reverse declaration order, and that is the teardown order: vk_
  // (window, VkDevice, instance) outlives guidegraph's Device, which outlives everything
  // built on it. Declare any new owner of a Graph, GpuScene or other device object below
  // device_, and none above it.
  ViewerOptions options_;
  GLFWwindow* window_ = nullptr;  // owned by vk_
  std::unique_ptr<Vulkan> vk_;
  std::unique_ptr<Device> device_;
  std::unique_ptr<PassRegistry> registry_;
  std::unique_ptr<ShaderLibrary> shaders_;
  std::shared_ptr<Scene> scene_;
  std::unique_ptr<GpuScene> gpuScene_;
  std::unique_ptr<Graph> graph_;
  std::filesystem::path graphFile_;
  std::vector<std::filesystem::path> graphs_;
  std::string displayed_;
  uint32_t width_ = 0, height_ = 0;
  bool ui_ = true;
  bool resizePending_ = false;
  uint64_t presented_ = 0;
  // Camera.
  Camera camera_;
  CameraController controller_;
  float pathTime_ = 0.0f;
  // Timing.
  std::chrono::steady_clock::time_point last_;
  double cpuFrameMs_ = 0.0, averageFrameMs_ = 0.0;
  std::deque<std::vector<PassTiming>> timingHistory_;
  std::string status_;
  // Render scale, split view and inspector.
  float renderScale_ = 1.0f;
  std::unique_ptr<Graph> split_;
  std::filesystem::path splitFile_;
  std::string splitDisplayed_;
  float splitPosition_ = 0.5f;
  bool draggingDivider_ = false;
  bool inspecting_ = false;
  int inspectX_ = -1, inspectY_ = -1;
  std::optional<GuideProbe> inspection_;
  int inspectorView_ = 2;  // which density the inspector paints (GuideProbe::Density order)
};

}  // namespace viewer
}  // namespace guidegraph
