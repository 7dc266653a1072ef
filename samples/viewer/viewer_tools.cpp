// The viewer's comparison and inspection tools: the render scale, the split view of two
// graphs and the guide inspector's probe (viewer.h).
#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "guidegraph/device.h"
#include "guidegraph/error.h"
#include "guidegraph/resource.h"
#include "viewer.h"

namespace guidegraph::viewer {

void Viewer::setRenderScale(float scale) {
  renderScale_ = std::clamp(scale, kMinRenderScale, 1.0f);
  waitIdle();
  for (Graph* g : {graph_.get(), split_.get()}) {
    if (g && (g->width() != renderWidth() || g->height() != renderHeight()))
      g->resize(renderWidth(), renderHeight());
  }
  if (inspecting_) {
    inspectX_ = std::min(inspectX_, int(renderWidth()) - 1);
    inspectY_ = std::min(inspectY_, int(renderHeight()) - 1);
    inspectPixel(inspectX_, inspectY_);
  }
  status_ = "render scale " + std::to_string(renderScale_).substr(0, 4) + ": " +
            std::to_string(renderWidth()) + "x" + std::to_string(renderHeight());
}

void Viewer::setSplit(const std::filesystem::path& graph) {
  split_ = makeGraph(graph);
  splitFile_ = graph;
  std::vector<std::string> shown = displayableOutputsOf(*split_);
  if (shown.empty()) {
    split_.reset();
    splitFile_.clear();
    throw Error(graph.string() + ": the graph marks no displayable texture");
  }
  bool same = std::find(shown.begin(), shown.end(), displayed_) != shown.end();
  splitDisplayed_ = same ? displayed_ : shown[0];
  status_ = "split: " + graphFile_.filename().string() + " | " + graph.filename().string();
}

void Viewer::clearSplit() {
  waitIdle();
  split_.reset();
  splitFile_.clear();
  splitDisplayed_.clear();
}

void Viewer::setSplitPosition(float position) {
  splitPosition_ = std::clamp(position, 0.0f, 1.0f);
}

void Viewer::selectSplitOutput(const std::string& passDotPort) {
  if (!split_) throw Error("no split view");
  std::vector<std::string> shown = displayableOutputsOf(*split_);
  if (std::find(shown.begin(), shown.end(), passDotPort) == shown.end())
    throw Error("cannot display '" + passDotPort + "' of the split graph");
  splitDisplayed_ = passDotPort;
}

std::string Viewer::guideDebugPass() const {
  for (const GraphDesc::Pass& p : graph_->desc().passes)
    if (p.type == "GuideDebug") return p.name;
  return "";
}

void Viewer::inspectPixel(int x, int y) {
  std::string pass = guideDebugPass();
  if (pass.empty())
    throw Error(graphFile_.filename().string() +
                " has no GuideDebug pass to inspect with (try graphs/pg_debug.json)");
  if (x < 0 || y < 0 || x >= int(graph_->width()) || y >= int(graph_->height()))
    throw Error("pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") is outside the " +
                std::to_string(graph_->width()) + "x" + std::to_string(graph_->height()) +
                " image");
  // Not Viewer::setParam: moving the probe must not restart the guide's training.
  graph_->setParam(pass, "probeX", x);
  graph_->setParam(pass, "probeY", y);
  inspecting_ = true;
  inspectX_ = x;
  inspectY_ = y;
}

void Viewer::stopInspecting() {
  inspecting_ = false;
  inspection_.reset();
}

void Viewer::readInspection() {
  std::string pass = guideDebugPass();
  if (pass.empty()) return;
  GuideProbe probe =
      GuideProbe::parse(readBuffer<float>(*device_, graph_->buffer(pass + ".probe")));
  // A frame recorded before the probe moved still shows the old pixel.
  if (probe.pixelX == inspectX_ && probe.pixelY == inspectY_) inspection_ = probe;
}

std::pair<int, int> Viewer::graphPixelAt(double windowX, double windowY) const {
  double sx = double(graph_->width()) / double(std::max(1u, width_));
  double sy = double(graph_->height()) / double(std::max(1u, height_));
  return {int(std::floor(windowX * sx)), int(std::floor(windowY * sy))};
}

// The divider of the split view and Ctrl + click for the inspector; the camera gets the
// mouse otherwise.
void Viewer::pointerInput() {
  ImGuiIO& io = ImGui::GetIO();
  double x, y;
  glfwGetCursorPos(window_, &x, &y);
  // GLFW reports the cursor in window coordinates; the images are in framebuffer pixels.
  int windowW = 1, windowH = 1;
  glfwGetWindowSize(window_, &windowW, &windowH);
  x *= double(width_) / double(std::max(1, windowW));
  y *= double(height_) / double(std::max(1, windowH));
  bool pressed = ImGui::IsMouseClicked(ImGuiMouseButton_Left) && !io.WantCaptureMouse;
  bool held = glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
  if (split_) {
    double dividerX = double(splitPosition_) * double(width_);
    if (pressed && std::abs(x - dividerX) <= 6.0) draggingDivider_ = true;
    if (draggingDivider_ && held) setSplitPosition(float(x / double(std::max(1u, width_))));
    if (!held) draggingDivider_ = false;
  }
  if (pressed && io.KeyCtrl && !draggingDivider_) {
    auto [px, py] = graphPixelAt(x, y);
    try {
      inspectPixel(px, py);
    } catch (const Error& e) {
      status_ = e.what();
    }
  }
}

}  // namespace guidegraph::viewer
