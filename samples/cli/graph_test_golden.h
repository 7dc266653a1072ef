// Goldens of `guidegraph test`: per case a folder <goldens>/<case>/ with golden.json (what the
// golden was made from), one EXR per checked output (the image, or for a statistical check the
// mean over the golden's seeds) and, for a statistical check, <output>.blocks: per-block mean,
// variance and 4th central moment over the seeds (layout in docs/testing.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "graph_test_stats.h"
#include "guidegraph/image_io.h"

namespace guidegraph::cli {

// Per-block statistics of one output over seeds. Blocks are block x block pixels, row-major from
// the top-left; the last column and row may be partial (ceil(width / block) columns).
struct BlockStats {
  uint32_t width = 0, height = 0, block = 8;
  uint32_t blocksX = 0, blocksY = 0;
  std::vector<stats::Moments> blocks;
};

// The per-block samples of one image: the mean over each block's pixels of the luminance
// (Rec. 709 weights on r, g, b) for 3 or 4 channels, else of the mean of the channels.
std::vector<double> blockSamples(const Image& image, uint32_t block);
uint32_t blocksAlong(uint32_t pixels, uint32_t block);

// Accumulates per-seed block samples into BlockStats.
BlockStats blockStats(const std::vector<std::vector<double>>& perSeed, uint32_t width,
                      uint32_t height, uint32_t block);

// The .blocks file: written atomically; read with errors naming the file and what is wrong.
void writeBlockStats(const std::filesystem::path& file, const BlockStats& stats);
BlockStats readBlockStats(const std::filesystem::path& file);

// A file's content hash (FNV-1a, hex) for golden.json's record of its inputs.
std::string fileHash(const std::filesystem::path& file);

// "trace.color" -> a file-name-safe stem ("trace.color").
std::string outputStem(const std::string& output);

}  // namespace guidegraph::cli
