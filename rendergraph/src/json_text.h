// Strict JSON reading shared by every JSON input (graph files, scene descriptions, glTF):
// a nesting limit checked before any parser recurses, duplicate keys rejected, and every
// error naming the file, the line and column (or JSON path) and the cause. Not installed.
#pragma once

#include <cfloat>
#include <cmath>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace guidegraph::detail {

// Deepest nesting of arrays and objects accepted in any JSON input (docs/graph-format.md).
// The shipped files nest at most 8 deep; the limit keeps recursive consumers (tinygltf, JSON
// copies) far from the stack's end.
constexpr size_t kMaxJsonDepth = 128;

// Throws Error("FILE:LINE:COLUMN: JSON nesting deeper than 128 levels ...") when `text` has
// more than `maxDepth` nested arrays or objects. Brackets inside strings do not count; the
// text need not be valid JSON.
void checkJsonNesting(std::string_view text, const std::string& file,
                      size_t maxDepth = kMaxJsonDepth);

// "LINE:COLUMN" of a byte offset (1-based), for messages editors understand.
std::string lineColumn(std::string_view text, size_t offset);

// Parses `text` strictly: nesting limited as above, duplicate keys rejected
// ("FILE: a.b.c: duplicate name (each key may appear once)"), and syntax errors, numbers out
// of range (1e999) and the rest reported as "FILE:LINE:COLUMN: JSON <cause>". Only
// guidegraph::Error escapes. JsonType: nlohmann::json or nlohmann::ordered_json (graphs keep
// their declaration order).
template <typename JsonType>
JsonType parseStrictJson(std::string_view text, const std::string& file);

// A finite number that fits a float: what every float field stored from JSON must be.
template <typename JsonType>
bool isFloatValue(const JsonType& value) {
  if (!value.is_number()) return false;
  double d = value.template get<double>();
  return std::isfinite(d) && std::fabs(d) <= double(FLT_MAX);
}

}  // namespace guidegraph::detail
