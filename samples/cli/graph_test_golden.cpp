#include "graph_test_golden.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "guidegraph/error.h"
#include "guidegraph/hash.h"

namespace guidegraph::cli {
namespace {

constexpr char kMagic[8] = {'G', 'G', 'B', 'L', 'O', 'C', 'K', '1'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 40;

void putU32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(char((v >> (8 * i)) & 0xff));
}
void putF64(std::string& out, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int i = 0; i < 8; ++i) out.push_back(char((bits >> (8 * i)) & 0xff));
}
uint32_t getU32(const std::string& in, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(uint8_t(in[at + i])) << (8 * i);
  return v;
}
double getF64(const std::string& in, size_t at) {
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits |= uint64_t(uint8_t(in[at + i])) << (8 * i);
  double v;
  std::memcpy(&v, &bits, 8);
  return v;
}

std::string readAll(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot read the file");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

uint32_t blocksAlong(uint32_t pixels, uint32_t block) {
  return (pixels + block - 1) / block;
}

std::vector<double> blockSamples(const Image& image, uint32_t block) {
  uint32_t bx = blocksAlong(image.width, block), by = blocksAlong(image.height, block);
  std::vector<double> sum(size_t(bx) * by, 0.0), count(size_t(bx) * by, 0.0);
  const uint32_t c = image.channels;
  for (uint32_t y = 0; y < image.height; ++y) {
    for (uint32_t x = 0; x < image.width; ++x) {
      const float* p = &image.pixels[(size_t(y) * image.width + x) * c];
      double v = 0;
      if (c >= 3) {
        v = 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
      } else {
        for (uint32_t k = 0; k < c; ++k) v += p[k];
        v /= double(c);
      }
      size_t b = size_t(y / block) * bx + x / block;
      sum[b] += v;
      count[b] += 1;
    }
  }
  for (size_t b = 0; b < sum.size(); ++b) sum[b] /= count[b];
  return sum;
}

BlockStats blockStats(const std::vector<std::vector<double>>& perSeed, uint32_t width,
                      uint32_t height, uint32_t block) {
  BlockStats s;
  s.width = width;
  s.height = height;
  s.block = block;
  s.blocksX = blocksAlong(width, block);
  s.blocksY = blocksAlong(height, block);
  size_t count = size_t(s.blocksX) * s.blocksY;
  for (size_t b = 0; b < count; ++b) {
    std::vector<double> values;
    values.reserve(perSeed.size());
    for (const auto& seed : perSeed) values.push_back(seed.at(b));
    s.blocks.push_back(stats::moments(values));
  }
  return s;
}

void writeBlockStats(const std::filesystem::path& file, const BlockStats& s) {
  std::string out(kMagic, 8);
  putU32(out, kVersion);
  putU32(out, s.width);
  putU32(out, s.height);
  putU32(out, s.block);
  putU32(out, s.blocksX);
  putU32(out, s.blocksY);
  putU32(out, s.blocks.empty() ? 0 : s.blocks[0].n);
  putU32(out, 0);
  for (const auto& b : s.blocks) putF64(out, b.mean);
  for (const auto& b : s.blocks) putF64(out, b.variance);
  for (const auto& b : s.blocks) putF64(out, b.m4);
  writeFileAtomically(file, out);
}

BlockStats readBlockStats(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::string in = readAll(file);
  if (in.size() < kHeaderBytes || std::memcmp(in.data(), kMagic, 8) != 0)
    throw Error(name + ": expected a guidegraph block-statistics file (magic GGBLOCK1)");
  if (getU32(in, 8) != kVersion)
    throw Error(name + ": version: expected 1, got " + std::to_string(getU32(in, 8)));
  BlockStats s;
  s.width = getU32(in, 12);
  s.height = getU32(in, 16);
  s.block = getU32(in, 20);
  s.blocksX = getU32(in, 24);
  s.blocksY = getU32(in, 28);
  uint32_t seeds = getU32(in, 32);
  if (s.block == 0 || s.blocksX != blocksAlong(s.width, s.block) ||
      s.blocksY != blocksAlong(s.height, s.block) || s.blocksX > 16384 || s.blocksY > 16384)
    throw Error(name + ": header: blocks " + std::to_string(s.blocksX) + "x" +
                std::to_string(s.blocksY) + " do not tile " + std::to_string(s.width) + "x" +
                std::to_string(s.height) + " in blocks of " + std::to_string(s.block));
  size_t count = size_t(s.blocksX) * s.blocksY;
  if (in.size() != kHeaderBytes + 24 * count)
    throw Error(name + ": expected " + std::to_string(kHeaderBytes + 24 * count) + " bytes for " +
                std::to_string(count) + " blocks, got " + std::to_string(in.size()));
  s.blocks.resize(count);
  for (size_t b = 0; b < count; ++b) {
    stats::Moments& m = s.blocks[b];
    m.n = seeds;
    m.mean = getF64(in, kHeaderBytes + 8 * b);
    m.variance = getF64(in, kHeaderBytes + 8 * (count + b));
    m.m4 = getF64(in, kHeaderBytes + 8 * (2 * count + b));
    if (!std::isfinite(m.mean) || !std::isfinite(m.variance) || !std::isfinite(m.m4))
      throw Error(name + ": block " + std::to_string(b) + " (" + std::to_string(b % s.blocksX) +
                  ", " + std::to_string(b / s.blocksX) +
                  "): expected finite statistics, got NaN "
                  "or infinity");
  }
  return s;
}

std::string fileHash(const std::filesystem::path& file) {
  return hashHex(fnv1a(readAll(file)));
}

std::string outputStem(const std::string& output) {
  std::string stem = output;
  for (char& c : stem) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') c = '_';
  }
  return stem;
}

}  // namespace guidegraph::cli
