// Shared by the fuzz harnesses: a private folder for inputs that the loaders read from files.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace guidegraph::fuzz {

// This process's scratch folder, under $GUIDEGRAPH_FUZZ_SCRATCH (scripts/fuzz.sh sets it and
// removes it afterwards: libFuzzer ends with _Exit, so no atexit handler would run) or the
// system temp folder.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    const char* env = std::getenv("GUIDEGRAPH_FUZZ_SCRATCH");
    std::filesystem::path base = env ? env : std::filesystem::temp_directory_path();
    auto d = base / ("guidegraph-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::filesystem::path writeInput(const std::string& name, const uint8_t* data, size_t size) {
  std::filesystem::path file = scratch() / name;
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return file;
}

}  // namespace guidegraph::fuzz
