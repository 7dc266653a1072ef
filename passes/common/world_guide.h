// Sizes of the world-space guide's buffers, for the two passes that declare them
// (GuidedPathTrace writes the samples, WorldGuide the cells); they mirror
// common/world_guide.glsl.
#pragma once

#include <cstdint>

namespace guidegraph {

constexpr uint64_t kWorldSamplesPerPixel = 4;  // WORLD_SAMPLES_PER_PIXEL
constexpr uint64_t kWorldSampleBytes = 32;     // WorldSample
constexpr uint64_t kWorldHeaderBytes = 64;     // WorldGuideHeader
constexpr uint64_t kWorldCellBytes = 48;       // WorldCell
constexpr uint64_t kWorldBatch = 25;           // WORLD_BATCH (GUIDING_MAX_SAMPLES)
constexpr uint64_t kWorldBatchedBytes = 16;    // one batched sample (uvec4)

}  // namespace guidegraph
