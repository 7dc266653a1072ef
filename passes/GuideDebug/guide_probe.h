// GuideDebug's `probe` buffer as C++ reads it: one pixel's lobes, BRDF, window VPLs and
// densities over the concentric square. The layout is written by GuideProbe.comp (its header
// comment is the reference).
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

namespace guidegraph {

struct GuideProbe {
  static constexpr uint32_t kGrid = 32;  // densities per side of the square
  static constexpr uint32_t kMaxLobes = 4;
  static constexpr uint32_t kWindowVpls = 25;  // the 5x5 training window, row by row
  static constexpr uint32_t kVplsAt = 12;
  static constexpr uint32_t kSquareAt = kVplsAt + 3 * kWindowVpls;
  static constexpr uint32_t kDiskAt = kSquareAt + kGrid * kGrid;
  static constexpr uint32_t kVec4s = kDiskAt + kGrid * kGrid;
  static constexpr uint64_t kBytes = uint64_t(kVec4s) * 16;

  struct Lobe {
    float meanX = 0, meanY = 0, weight = 0, epochs = 0;
    float covXX = 0, covXY = 0, covYY = 0;
    bool finite = false;
  };
  struct WindowVpl {
    float squareX = -1, squareY = -1;  // -1: invalid or below this pixel's hemisphere
    float radianceLuminance = 0;
    uint32_t flags = 0;  // VPL_* bits (passes/common/vpl.glsl)
    float trainingWeight = 0, sourcePdf = 0, brdfPdf = 0;
    float direction[3] = {0, 0, 0};  // in the pixel's frame, z along the normal
    bool inSquare() const { return squareX >= 0.0f && squareY >= 0.0f; }
  };
  // Densities of the lobes' share, the BRDF's pdf and the whole mixture, and the luminance of
  // brdf cos; `square` in square measure, `disk` in solid angle (-1 outside the disk).
  struct Density {
    float lobes = 0, brdf = 0, mixture = 0, brdfCos = 0;
  };

  int32_t pixelX = -1, pixelY = -1;
  uint32_t lobeCount = 0;
  bool valid = false;  // the pixel has a surface
  float normal[3] = {0, 0, 1};
  float roughness = 0, metallic = 0, specular = 0;
  float baseColor[3] = {0, 0, 0};
  float wo[3] = {0, 0, 1};
  std::array<Lobe, kMaxLobes> lobes{};
  std::array<WindowVpl, kWindowVpls> vpls{};
  std::vector<Density> square;  // kGrid * kGrid cells of the concentric square, row y = 0 first
  std::vector<Density> disk;    // kGrid * kGrid cells of [-1, 1]^2, the hemisphere from above

  static constexpr uint32_t kVplFlagValid = 1, kVplFlagBrdfSampled = 2, kVplFlagEscaped = 4;

  // `data` holds the buffer as floats (kVec4s * 4 of them).
  static GuideProbe parse(const std::vector<float>& data) {
    GuideProbe p;
    if (data.size() < size_t(kVec4s) * 4) return p;
    auto at = [&](uint32_t vec4, uint32_t c) { return data[size_t(vec4) * 4 + c]; };
    p.pixelX = int32_t(at(0, 0));
    p.pixelY = int32_t(at(0, 1));
    p.lobeCount = uint32_t(at(0, 2));
    p.valid = at(0, 3) > 0.5f;
    for (int c = 0; c < 3; ++c) {
      p.normal[c] = at(1, c);
      p.baseColor[c] = at(2, c);
      p.wo[c] = at(3, c);
    }
    p.roughness = at(1, 3);
    p.metallic = at(2, 3);
    p.specular = at(3, 3);
    for (uint32_t j = 0; j < kMaxLobes; ++j) {
      Lobe& l = p.lobes[j];
      l = {at(4 + 2 * j, 0), at(4 + 2 * j, 1), at(4 + 2 * j, 2), at(4 + 2 * j, 3),
           at(5 + 2 * j, 0), at(5 + 2 * j, 1), at(5 + 2 * j, 2), at(5 + 2 * j, 3) > 0.5f};
    }
    for (uint32_t i = 0; i < kWindowVpls; ++i) {
      WindowVpl& v = p.vpls[i];
      uint32_t a = kVplsAt + 3 * i;
      v.squareX = at(a, 0);
      v.squareY = at(a, 1);
      v.radianceLuminance = at(a, 2);
      float flagBits = at(a, 3);
      std::memcpy(&v.flags, &flagBits, sizeof v.flags);
      v.trainingWeight = at(a + 1, 0);
      v.sourcePdf = at(a + 1, 1);
      v.brdfPdf = at(a + 1, 2);
      for (int c = 0; c < 3; ++c) v.direction[c] = at(a + 2, c);
    }
    p.square.resize(size_t(kGrid) * kGrid);
    p.disk.resize(size_t(kGrid) * kGrid);
    for (uint32_t i = 0; i < kGrid * kGrid; ++i) {
      p.square[i] = {at(kSquareAt + i, 0), at(kSquareAt + i, 1), at(kSquareAt + i, 2),
                     at(kSquareAt + i, 3)};
      p.disk[i] = {at(kDiskAt + i, 0), at(kDiskAt + i, 1), at(kDiskAt + i, 2), at(kDiskAt + i, 3)};
    }
    return p;
  }
};

}  // namespace guidegraph
