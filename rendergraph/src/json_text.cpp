#include "json_text.h"

#include <set>
#include <vector>

#include "guidegraph/error.h"

namespace guidegraph::detail {

std::string lineColumn(std::string_view text, size_t offset) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return std::to_string(line) + ":" + std::to_string(column);
}

void checkJsonNesting(std::string_view text, const std::string& file, size_t maxDepth) {
  size_t depth = 0;
  bool inString = false, escaped = false;
  for (size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (inString) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        inString = false;
      continue;
    }
    if (c == '"') {
      inString = true;
    } else if (c == '[' || c == '{') {
      if (++depth > maxDepth) {
        throw Error(file + ":" + lineColumn(text, i) + ": JSON nesting deeper than " +
                    std::to_string(maxDepth) + " levels of arrays and objects (the limit)");
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

namespace {

// nlohmann's DOM builder, plus a path of where the parser is (for duplicate keys) and the
// position of the first error (the DOM builder would throw without it).
template <typename Json>
class StrictSax {
 public:
  explicit StrictSax(Json& root) : dom_(root, false) {}

  bool null() {
    return value([&] { return dom_.null(); });
  }
  bool boolean(bool v) {
    return value([&] { return dom_.boolean(v); });
  }
  bool number_integer(typename Json::number_integer_t v) {
    return value([&] { return dom_.number_integer(v); });
  }
  bool number_unsigned(typename Json::number_unsigned_t v) {
    return value([&] { return dom_.number_unsigned(v); });
  }
  bool number_float(typename Json::number_float_t v, const typename Json::string_t& s) {
    return value([&] { return dom_.number_float(v, s); });
  }
  bool string(typename Json::string_t& v) {
    return value([&] { return dom_.string(v); });
  }
  bool binary(typename Json::binary_t& v) {
    return value([&] { return dom_.binary(v); });
  }

  bool start_object(size_t n) {
    enterValue();
    if (frames_.size() >= kMaxJsonDepth) return tooDeep();
    frames_.push_back({false, 0, {}, {}});
    return dom_.start_object(n);
  }
  bool end_object() {
    frames_.pop_back();
    return dom_.end_object();
  }
  bool start_array(size_t n) {
    enterValue();
    if (frames_.size() >= kMaxJsonDepth) return tooDeep();
    frames_.push_back({true, 0, {}, {}});
    return dom_.start_array(n);
  }
  bool end_array() {
    frames_.pop_back();
    return dom_.end_array();
  }
  bool key(typename Json::string_t& k) {
    Frame& f = frames_.back();
    f.key = k;
    if (!f.keys.insert(k).second && duplicate_.empty()) {
      duplicate_ = path();
      return false;
    }
    return dom_.key(k);
  }

  bool parse_error(size_t position, const std::string& token,
                   const nlohmann::detail::exception& e) {
    // `position` counts the characters read: a syntax error is at the last of them, a
    // number out of range starts its token.
    size_t back = e.id == 406 ? token.size() : 1;
    errorPosition_ = position >= back ? position - back : 0;
    error_ = e.what();
    errorId_ = e.id;
    return false;
  }

  const std::string& duplicate() const { return duplicate_; }
  const std::string& error() const { return error_; }
  int errorId() const { return errorId_; }
  size_t errorPosition() const { return errorPosition_; }
  bool tooDeepHit() const { return tooDeep_; }

 private:
  struct Frame {
    bool array;
    size_t count;  // elements started, for arrays
    std::string key;
    std::set<std::string> keys;
  };

  template <typename F>
  bool value(F&& f) {
    enterValue();
    return f();
  }
  void enterValue() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().count;
  }
  bool tooDeep() {
    tooDeep_ = true;
    return false;
  }
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (f.array)
        p += "[" + std::to_string(f.count - 1) + "]";
      else
        p += (p.empty() ? "" : ".") + f.key;
    }
    return p;
  }

  nlohmann::detail::json_sax_dom_parser<Json> dom_;
  std::vector<Frame> frames_;
  std::string duplicate_, error_;
  int errorId_ = 0;
  size_t errorPosition_ = 0;
  bool tooDeep_ = false;
};

// "[json.exception.parse_error.101] parse error at line 1, column 3: syntax error while
// parsing value - ..." -> "syntax error while parsing value - ...".
std::string causeOf(const std::string& what) {
  size_t cut = what.find("syntax error");
  if (cut != std::string::npos) return what.substr(cut);
  cut = what.find("] ");
  std::string cause = cut == std::string::npos ? what : what.substr(cut + 2);
  if (cause.rfind("number overflow", 0) == 0) cause += " (numbers must be finite and fit a double)";
  return cause;
}

}  // namespace

template <typename Json>
Json parseStrictJson(std::string_view text, const std::string& file) {
  checkJsonNesting(text, file);
  Json root;
  StrictSax<Json> sax(root);
  bool ok = false;
  try {
    ok = Json::sax_parse(text.begin(), text.end(), &sax);
  } catch (const typename Json::exception& e) {
    throw Error(file + ": JSON " + causeOf(e.what()));
  }
  if (ok) return root;
  if (!sax.duplicate().empty())
    throw Error(file + ": " + sax.duplicate() + ": duplicate name (each key may appear once)");
  if (sax.tooDeepHit())  // checkJsonNesting stops these first; kept as a second guard
    throw Error(file + ": JSON nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  throw Error(file + ":" + lineColumn(text, sax.errorPosition()) + ": JSON " +
              causeOf(sax.error()));
}

template nlohmann::json parseStrictJson<nlohmann::json>(std::string_view, const std::string&);
template nlohmann::ordered_json parseStrictJson<nlohmann::ordered_json>(std::string_view,
                                                                        const std::string&);

}  // namespace guidegraph::detail
