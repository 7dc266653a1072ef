// The guide inspector's window: one pixel's learned lobes, its BRDF and the VPLs of its 5x5
// training window, drawn over the concentric square and over the hemisphere seen from above,
// from GuideDebug's probe (passes/GuideDebug/guide_probe.h).
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "viewer.h"

namespace guidegraph::viewer {
namespace {

constexpr float kCanvas = 180.0f;

// The ramp GuideDebug.comp uses (dark blue, teal, yellow), for t in [0, 1].
ImU32 rampColor(float t) {
  t = std::clamp(t, 0.0f, 1.0f);
  const float a[3] = {0.07f, 0.04f, 0.33f}, b[3] = {0.13f, 0.57f, 0.55f},
              c[3] = {0.99f, 0.91f, 0.14f};
  float rgb[3];
  for (int i = 0; i < 3; ++i)
    rgb[i] = t < 0.5f ? a[i] + (b[i] - a[i]) * 2.0f * t : b[i] + (c[i] - b[i]) * (2.0f * t - 1.0f);
  return IM_COL32(int(rgb[0] * 255), int(rgb[1] * 255), int(rgb[2] * 255), 255);
}

float valueOf(const GuideProbe::Density& d, int view) {
  switch (view) {
    case 0:
      return d.lobes;
    case 1:
      return d.brdf;
    case 2:
      return d.mixture;
    default:
      return d.brdfCos;
  }
}

// Paints a grid of densities into a square canvas (row 0 at the bottom, as y points up in
// both the square and the hemisphere's top view), square-root scaled to the grid's peak.
void paintGrid(ImDrawList* draw, ImVec2 origin, const std::vector<GuideProbe::Density>& grid,
               int view) {
  const int n = int(GuideProbe::kGrid);
  float peak = 0.0f;
  for (const auto& d : grid) peak = std::max(peak, valueOf(d, view));
  float cell = kCanvas / float(n);
  for (int row = 0; row < n; ++row) {
    for (int col = 0; col < n; ++col) {
      float v = valueOf(grid[size_t(row * n + col)], view);
      if (v < 0.0f) continue;  // outside the disk
      float t = peak > 0.0f ? std::sqrt(v / peak) : 0.0f;
      ImVec2 a(origin.x + float(col) * cell, origin.y + kCanvas - float(row + 1) * cell);
      draw->AddRectFilled(a, ImVec2(a.x + cell + 0.5f, a.y + cell + 0.5f), rampColor(t));
    }
  }
}

// Canvas position of a point of [0, 1]^2 (y up).
ImVec2 onCanvas(ImVec2 origin, float x, float y) {
  return ImVec2(origin.x + x * kCanvas, origin.y + (1.0f - y) * kCanvas);
}

void drawVpls(ImDrawList* draw, ImVec2 origin, const GuideProbe& probe, bool square) {
  float peak = 0.0f;
  for (const auto& v : probe.vpls) peak = std::max(peak, v.trainingWeight);
  for (const auto& v : probe.vpls) {
    if (!v.inSquare()) continue;
    float x = square ? v.squareX : 0.5f + 0.5f * v.direction[0];
    float y = square ? v.squareY : 0.5f + 0.5f * v.direction[1];
    bool brdf = (v.flags & GuideProbe::kVplFlagBrdfSampled) != 0;
    float radius = 2.0f + (peak > 0.0f ? 4.0f * v.trainingWeight / peak : 0.0f);
    ImU32 color = brdf ? IM_COL32(255, 255, 255, 230) : IM_COL32(255, 140, 40, 230);
    draw->AddCircle(onCanvas(origin, x, y), radius, color, 12, 1.5f);
  }
}

// The one-sigma ellipse of each lobe over the square.
void drawLobes(ImDrawList* draw, ImVec2 origin, const GuideProbe& probe) {
  for (uint32_t j = 0; j < std::min(probe.lobeCount, GuideProbe::kMaxLobes); ++j) {
    const GuideProbe::Lobe& l = probe.lobes[j];
    if (!l.finite || l.epochs < 1.0f) continue;
    // Cholesky factor of the covariance maps the unit circle onto the ellipse.
    float l11 = std::sqrt(std::max(l.covXX, 0.0f));
    float l21 = l11 > 0.0f ? l.covXY / l11 : 0.0f;
    float l22 = std::sqrt(std::max(l.covYY - l21 * l21, 0.0f));
    ImVec2 points[48];
    for (int i = 0; i < 48; ++i) {
      float a = 2.0f * 3.14159265f * float(i) / 48.0f, cx = std::cos(a), cy = std::sin(a);
      points[i] = onCanvas(origin, l.meanX + l11 * cx, l.meanY + l21 * cx + l22 * cy);
    }
    draw->AddPolyline(points, 48, IM_COL32(255, 60, 60, 255), ImDrawFlags_Closed, 1.5f);
  }
}

}  // namespace

void Viewer::drawInspector() {
  if (!inspecting_) return;
  ImGui::SetNextWindowPos(ImVec2(float(width_) - 400.0f, 8.0f), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(ImVec2(392.0f, 0.0f), ImGuiCond_FirstUseEver);
  std::string title = "guide at pixel (" + std::to_string(inspectX_) + ", " +
                      std::to_string(inspectY_) + ")###inspector";
  bool open = true;
  ImGui::Begin(title.c_str(), &open);
  if (!open) defer([this] { stopInspecting(); });
  if (!inspection_) {
    ImGui::TextDisabled("waiting for a frame...");
    ImGui::End();
    return;
  }
  const GuideProbe& p = *inspection_;
  if (!p.valid) {
    ImGui::TextDisabled("no surface here (background): nothing is guided");
    ImGui::End();
    return;
  }
  ImGui::Text("roughness %.3f  metallic %.2f  specular %.2f", p.roughness, p.metallic, p.specular);
  for (uint32_t j = 0; j < std::min(p.lobeCount, GuideProbe::kMaxLobes); ++j) {
    const GuideProbe::Lobe& l = p.lobes[j];
    float sx = std::sqrt(std::max(l.covXX, 0.0f)), sy = std::sqrt(std::max(l.covYY, 0.0f));
    float rho = sx > 0.0f && sy > 0.0f ? l.covXY / (sx * sy) : 0.0f;
    ImGui::Text("lobe %u: pi %.3f  k %.0f  mean (%.3f, %.3f)  sigma (%.3f, %.3f)  rho %.2f%s", j,
                l.weight, l.epochs, l.meanX, l.meanY, sx, sy, rho,
                l.epochs < 1.0f ? "  (untrained: BRDF only)" : "");
  }
  int valid = 0, brdf = 0, inside = 0;
  for (const auto& v : p.vpls) {
    valid += (v.flags & GuideProbe::kVplFlagValid) != 0;
    brdf += (v.flags & GuideProbe::kVplFlagBrdfSampled) != 0;
    inside += v.inSquare();
  }
  ImGui::Text("window VPLs: %d valid, %d BRDF-sampled, %d above this hemisphere", valid, brdf,
              inside);
  ImGui::RadioButton("lobes", &inspectorView_, 0);
  ImGui::SameLine();
  ImGui::RadioButton("BRDF pdf", &inspectorView_, 1);
  ImGui::SameLine();
  ImGui::RadioButton("mixture", &inspectorView_, 2);
  ImGui::SameLine();
  ImGui::RadioButton("brdf cos", &inspectorView_, 3);

  ImDrawList* draw = ImGui::GetWindowDrawList();
  ImVec2 square = ImGui::GetCursorScreenPos();
  ImVec2 disk(square.x + kCanvas + 12.0f, square.y);
  paintGrid(draw, square, p.square, inspectorView_);
  paintGrid(draw, disk, p.disk, inspectorView_);
  draw->AddCircle(ImVec2(disk.x + 0.5f * kCanvas, disk.y + 0.5f * kCanvas), 0.5f * kCanvas,
                  IM_COL32(200, 200, 200, 160), 64);
  drawLobes(draw, square, p);
  drawVpls(draw, square, p, true);
  drawVpls(draw, disk, p, false);
  ImGui::Dummy(ImVec2(2.0f * kCanvas + 12.0f, kCanvas));
  ImGui::TextDisabled("left: concentric square, right: hemisphere from above (x, y)");
  ImGui::TextDisabled("red: lobe 1-sigma; circles: VPLs, white BRDF-sampled, orange guided,");
  ImGui::TextDisabled("sized by training weight");
  ImGui::End();
}

}  // namespace guidegraph::viewer
