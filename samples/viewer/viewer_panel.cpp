// The viewer's panel (Dear ImGui): outputs, graphs, camera, timings, parameters, render
// scale, split view, and the guide inspector's window. Every action is deferred to a Viewer
// member function, run between frames (viewer.h).
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "guidegraph/device.h"
#include "guidegraph/registry.h"
#include "viewer.h"

namespace guidegraph::viewer {

void Viewer::drawUi() {
  ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(ImVec2(360, 0), ImGuiCond_FirstUseEver);
  ImGui::Begin("guidegraph");
  ImGui::Text("%s, %ux%u", device_->name().c_str(), width_, height_);
  ImGui::Text("frame %llu since reset, %llu presented", (unsigned long long)graph_->frameIndex(),
              (unsigned long long)presented_);
  ImGui::Text("frame time %.2f ms (mean %.2f ms, %.1f fps), wall clock", cpuFrameMs_,
              averageFrameMs_, averageFrameMs_ > 0.0 ? 1000.0 / averageFrameMs_ : 0.0);
  ImGui::Text("GPU %.2f ms (timestamps of frame %u back)", graph_->lastFrameMs(), kFramesInFlight);
  size_t messages = device_->validationMessages().size();
  if (messages) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%zu validation messages", messages);

  std::string graphName = graphFile_.filename().string();
  if (ImGui::BeginCombo("graph", graphName.c_str())) {
    for (const auto& g : graphs_) {
      bool selected = g == graphFile_;
      if (ImGui::Selectable(g.filename().string().c_str(), selected) && !selected)
        defer([this, g] { switchGraph(g); });
    }
    ImGui::EndCombo();
  }
  if (ImGui::BeginCombo("output", displayed_.c_str())) {
    for (const auto& o : displayableOutputs()) {
      if (ImGui::Selectable(o.c_str(), o == displayed_)) defer([this, o] { selectOutput(o); });
    }
    ImGui::EndCombo();
  }
  if (ImGui::Button("reset (F5)")) defer([this] { resetAccumulation(); });
  ImGui::SameLine();
  if (ImGui::Button("screenshot (F2)"))
    defer([this] { screenshot("screenshot-" + std::to_string(presented_)); });
  ImGui::SameLine();
  ImGui::TextDisabled("Tab hides");

  float scale = renderScale_;
  if (ImGui::SliderFloat("render scale", &scale, kMinRenderScale, 1.0f, "%.2f"))
    defer([this, scale] { setRenderScale(scale); });
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("the graphs render at %ux%u and are scaled up to the window", renderWidth(),
                      renderHeight());

  if (ImGui::CollapsingHeader("split view")) {
    bool on = split_ != nullptr;
    if (ImGui::Checkbox("compare two graphs", &on)) {
      if (on) {
        std::filesystem::path other = graphs_.size() > 1 ? graphs_[1] : graphFile_;
        for (const auto& g : graphs_)
          if (g.filename() == "pg.json" && g != graphFile_) other = g;
        defer([this, other] { setSplit(other); });
      } else {
        defer([this] { clearSplit(); });
      }
    }
    if (split_) {
      std::string right = splitFile_.filename().string();
      if (ImGui::BeginCombo("right graph", right.c_str())) {
        for (const auto& g : graphs_) {
          if (ImGui::Selectable(g.filename().string().c_str(), g == splitFile_) && g != splitFile_)
            defer([this, g] { setSplit(g); });
        }
        ImGui::EndCombo();
      }
      if (ImGui::BeginCombo("right output", splitDisplayed_.c_str())) {
        for (const std::string& o : displayableOutputsOf(*split_)) {
          if (ImGui::Selectable(o.c_str(), o == splitDisplayed_))
            defer([this, o] { selectSplitOutput(o); });
        }
        ImGui::EndCombo();
      }
      ImGui::SliderFloat("divider", &splitPosition_, 0.0f, 1.0f, "%.2f");
      ImGui::TextDisabled("left: %s, right: %s; drag the divider in the image",
                          graphFile_.filename().string().c_str(), right.c_str());
    }
  }

  if (ImGui::CollapsingHeader("guide inspector")) {
    if (guideDebugPass().empty()) {
      ImGui::TextWrapped("needs a GuideDebug pass: switch to pg_debug.json");
    } else {
      ImGui::TextWrapped("Ctrl + left click a pixel to see what the guide learned there");
      if (inspecting_ && ImGui::Button("stop inspecting")) defer([this] { stopInspecting(); });
    }
  }

  if (ImGui::CollapsingHeader("camera", ImGuiTreeNodeFlags_DefaultOpen)) {
    int mode = int(controller_.mode);
    bool changed = ImGui::RadioButton("fly", &mode, 0);
    ImGui::SameLine();
    changed |= ImGui::RadioButton("orbit", &mode, 1);
    ImGui::SameLine();
    if (!scene_->cameraPath.empty()) changed |= ImGui::RadioButton("path", &mode, 2);
    if (changed) defer([this, mode] { setCameraMode(CameraMode(mode)); });
    ImGui::SliderFloat("speed (m/s)", &controller_.speed, 0.01f, 100.0f, "%.2f",
                       ImGuiSliderFlags_Logarithmic);
    ImGui::TextDisabled(controller_.mode == CameraMode::Fly
                            ? "WASD, Q/E, right drag looks, Shift x5"
                            : "left drag orbits, wheel zooms");
    if (ImGui::Button("scene camera")) defer([this] { setCamera(scene_->camera); });
  }

  if (ImGui::CollapsingHeader("GPU timings", ImGuiTreeNodeFlags_DefaultOpen) &&
      !timingHistory_.empty()) {
    for (const PassTiming& latest : timingHistory_.back()) {
      std::vector<float> values;
      float mean = 0.0f, peak = 0.0f;
      for (const auto& frameTimings : timingHistory_) {
        for (const PassTiming& t : frameTimings) {
          if (t.pass == latest.pass) values.push_back(float(t.ms));
        }
      }
      for (float x : values) {
        mean += x;
        peak = std::max(peak, x);
      }
      mean /= float(std::max<size_t>(1, values.size()));
      std::string label = latest.pass + " " + std::to_string(mean).substr(0, 6) + " ms";
      ImGui::PlotHistogram(label.c_str(), values.data(), int(values.size()), 0, nullptr, 0.0f,
                           peak * 1.1f + 1e-3f, ImVec2(180, 28));
    }
  }

  if (ImGui::CollapsingHeader("parameters", ImGuiTreeNodeFlags_DefaultOpen)) {
    std::vector<std::string> culled = graph_->culledPasses();
    for (const GraphDesc::Pass& p : graph_->desc().passes) {
      const PassInfo* info = registry_->find(p.type);
      if (!info || info->schema.params().empty()) continue;
      bool isCulled = std::find(culled.begin(), culled.end(), p.name) != culled.end();
      std::string header = p.name + " (" + p.type + ")" + (isCulled ? " culled" : "");
      if (!ImGui::TreeNode(header.c_str())) continue;
      const Params& params = graph_->pass(p.name).params();
      for (const ParamDesc& d : info->schema.params()) {
        std::string label = d.name + (d.recompiles ? " *" : "") + "##" + p.name;
        const Json& value = params.get(d.name);
        Json changed;
        switch (d.type) {
          case ParamType::Bool: {
            bool b = value.get<bool>();
            if (ImGui::Checkbox(label.c_str(), &b)) changed = b;
            break;
          }
          case ParamType::Int: {
            int i = value.get<int>();
            int lo = d.min ? int(*d.min) : -1000000, hi = d.max ? int(*d.max) : 1000000;
            bool edited = hi - lo <= 64 ? ImGui::SliderInt(label.c_str(), &i, lo, hi)
                                        : ImGui::DragInt(label.c_str(), &i, 1.0f, lo, hi);
            if (edited) changed = std::clamp(i, lo, hi);
            break;
          }
          case ParamType::Float: {
            float f = value.get<float>();
            float lo = d.min ? float(*d.min) : -1e6f, hi = d.max ? float(*d.max) : 1e6f;
            bool edited = hi - lo <= 100.0f
                              ? ImGui::SliderFloat(label.c_str(), &f, lo, hi)
                              : ImGui::DragFloat(label.c_str(), &f,
                                                 std::max(0.001f, std::abs(f) * 0.01f), lo, hi);
            if (edited) changed = double(std::clamp(f, lo, hi));
            break;
          }
          case ParamType::Choice: {
            std::string current = value.get<std::string>();
            if (ImGui::BeginCombo(label.c_str(), current.c_str())) {
              for (const std::string& c : d.choices) {
                if (ImGui::Selectable(c.c_str(), c == current) && c != current) changed = c;
              }
              ImGui::EndCombo();
            }
            break;
          }
          case ParamType::Path:  // shown, not edited: a file is chosen in the graph or CLI
            ImGui::LabelText(label.c_str(), "%s", value.get<std::string>().c_str());
            break;
        }
        if (ImGui::IsItemHovered() && !d.doc.empty()) ImGui::SetTooltip("%s", d.doc.c_str());
        if (!changed.is_null()) {
          std::string pass = p.name, param = d.name;
          defer([this, pass, param, changed] { setParam(pass, param, changed); });
        }
      }
      ImGui::TreePop();
    }
  }
  if (!status_.empty()) ImGui::TextWrapped("%s", status_.c_str());
  ImGui::End();

  if (split_) {
    // The divider, and which graph is on which side.
    ImDrawList* draw = ImGui::GetForegroundDrawList();
    float x = splitPosition_ * float(width_);
    draw->AddLine(ImVec2(x, 0.0f), ImVec2(x, float(height_)), IM_COL32(255, 255, 255, 200), 2.0f);
    std::string left = graphFile_.stem().string(), right = splitFile_.stem().string();
    draw->AddText(ImVec2(x - 8.0f - ImGui::CalcTextSize(left.c_str()).x, float(height_) - 20.0f),
                  IM_COL32(255, 255, 255, 230), left.c_str());
    draw->AddText(ImVec2(x + 8.0f, float(height_) - 20.0f), IM_COL32(255, 255, 255, 230),
                  right.c_str());
  }
  drawInspector();
}

}  // namespace guidegraph::viewer
