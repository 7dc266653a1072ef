// JUnit XML and the Markdown report of `guidegraph test` (docs/testing.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "graph_test.h"
#include "guidegraph/error.h"

namespace guidegraph::cli {
namespace {

std::string xmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != '\t') break;
        out += c;
    }
  }
  return out;
}

std::string seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", s);
  return text;
}

// Display values in [0, 1]: 8-bit outputs as they are, HDR ones as x / (1 + x), then sRGB-ish.
float display(float v, bool alreadyDisplay) {
  if (!std::isfinite(v)) return 1.0f;
  if (alreadyDisplay) return std::clamp(v, 0.0f, 1.0f);
  v = std::max(v, 0.0f);
  return std::pow(v / (1.0f + v), 1.0f / 2.2f);
}

// Nearest-neighbour enlargement so a 48x27 image is readable in a report (at least 384 wide).
Image enlarge(const Image& image) {
  uint32_t k = std::max(1u, 384u / std::max(1u, image.width));
  Image out;
  out.width = image.width * k;
  out.height = image.height * k;
  out.channels = 4;
  out.pixels.resize(size_t(out.width) * out.height * 4);
  for (uint32_t y = 0; y < out.height; ++y)
    for (uint32_t x = 0; x < out.width; ++x)
      for (uint32_t c = 0; c < 4; ++c)
        out.pixels[(size_t(y) * out.width + x) * 4 + c] =
            image.pixels[(size_t(y / k) * image.width + x / k) * 4 + c];
  return out;
}

Image toDisplay(const Image& image, bool alreadyDisplay) {
  Image out;
  out.width = image.width;
  out.height = image.height;
  out.channels = 4;
  out.pixels.resize(size_t(image.width) * image.height * 4, 1.0f);
  for (size_t i = 0; i < size_t(image.width) * image.height; ++i) {
    for (uint32_t c = 0; c < 3; ++c) {
      uint32_t from = image.channels >= 3 ? c : 0;
      out.pixels[i * 4 + c] = display(image.pixels[i * image.channels + from], alreadyDisplay);
    }
  }
  return enlarge(out);
}

// |result - reference| summed over channels, scaled so the largest difference is white.
Image difference(const Image& a, const Image& b) {
  Image out;
  out.width = a.width;
  out.height = a.height;
  out.channels = 4;
  out.pixels.resize(size_t(a.width) * a.height * 4, 1.0f);
  std::vector<double> d(size_t(a.width) * a.height, 0.0);
  double largest = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    for (uint32_t c = 0; c < a.channels; ++c)
      d[i] += std::fabs(double(a.pixels[i * a.channels + c]) - b.pixels[i * b.channels + c]);
    if (std::isfinite(d[i])) largest = std::max(largest, d[i]);
  }
  for (size_t i = 0; i < d.size(); ++i) {
    float v = largest > 0 ? float(std::min(1.0, d[i] / largest)) : 0.0f;
    out.pixels[i * 4 + 0] = out.pixels[i * 4 + 1] = out.pixels[i * 4 + 2] = v;
  }
  return enlarge(out);
}

// Per block: red where the adjusted p-value is at most alpha (brighter the smaller), grey by
// -log10(p) / -log10(alpha) elsewhere.
Image pValueMap(const CheckResult& r, uint32_t width, uint32_t height) {
  Image out;
  out.width = width;
  out.height = height;
  out.channels = 4;
  out.pixels.resize(size_t(width) * height * 4, 1.0f);
  double limit = -std::log10(r.spec->alpha);
  for (uint32_t y = 0; y < height; ++y) {
    for (uint32_t x = 0; x < width; ++x) {
      size_t b = size_t(y / r.block) * r.blocksX + x / r.block;
      double p = std::max(r.blockP[b], 1e-300);
      double s = -std::log10(p) / limit;
      float* px = &out.pixels[(size_t(y) * width + x) * 4];
      if (r.blockP[b] <= r.spec->alpha) {
        px[0] = float(std::min(1.0, 0.5 + 0.5 * (s - 1.0) / 4.0));
        px[1] = px[2] = 0.0f;
      } else {
        px[0] = px[1] = px[2] = float(0.6 * s);
      }
    }
  }
  return enlarge(out);
}

}  // namespace

void writeJUnit(const std::string& file, const std::string& suite,
                const std::vector<CaseResult>& results) {
  size_t failures = 0, errors = 0;
  double total = 0;
  for (const CaseResult& r : results) {
    failures += r.status == CaseResult::Status::Fail;
    errors += r.status == CaseResult::Status::Error;
    total += r.seconds;
  }
  std::ostringstream xml;
  xml << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<testsuites>\n  <testsuite name=\"" << xmlEscape(suite) << "\" tests=\"" << results.size()
      << "\" failures=\"" << failures << "\" errors=\"" << errors << "\" time=\"" << seconds(total)
      << "\">\n";
  for (const CaseResult& r : results) {
    xml << "    <testcase classname=\"" << xmlEscape(suite) << "\" name=\""
        << xmlEscape(r.spec->name) << "\" time=\"" << seconds(r.seconds) << "\"";
    if (r.status == CaseResult::Status::Pass) {
      xml << "/>\n";
      continue;
    }
    const char* tag = r.status == CaseResult::Status::Fail ? "failure" : "error";
    std::string details;
    for (const CheckResult& c : r.checks)
      details += c.spec->output + " [" + modeName(c.spec->mode) + "] " +
                 (c.passed ? "ok: " : "FAIL: ") + c.summary + "\n";
    xml << ">\n      <" << tag << " message=\"" << xmlEscape(r.message) << "\">"
        << xmlEscape(details.empty() ? r.message : details) << "</" << tag
        << ">\n    </testcase>\n";
  }
  xml << "  </testsuite>\n</testsuites>\n";
  writeFileAtomically(file, xml.str());
}

void writeMarkdownReport(const std::string& dir, const std::string& manifest,
                         const std::vector<CaseResult>& results, const std::string& device) {
  std::filesystem::path folder(dir);
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec) throw Error("--report '" + dir + "': cannot create the folder: " + ec.message());
  std::ostringstream md;
  size_t passed = 0;
  for (const CaseResult& r : results) passed += r.status == CaseResult::Status::Pass;
  md << "# guidegraph test: " << manifest << "\n\n"
     << passed << " of " << results.size() << " case(s) passed on " << device << ".\n\n"
     << "| case | status | time (s) | checks |\n|---|---|---|---|\n";
  for (const CaseResult& r : results) {
    const char* status = r.status == CaseResult::Status::Pass   ? "pass"
                         : r.status == CaseResult::Status::Fail ? "**FAIL**"
                                                                : "**ERROR**";
    std::string checks;
    for (const CheckResult& c : r.checks)
      checks += (checks.empty() ? "" : "<br>") + c.spec->output + " (" + modeName(c.spec->mode) +
                "): " + (c.passed ? "ok" : "FAIL");
    if (r.status == CaseResult::Status::Error) checks = r.message;
    md << "| " << r.spec->name << " | " << status << " | " << seconds(r.seconds) << " | " << checks
       << " |\n";
  }
  for (const CaseResult& r : results) {
    if (r.status == CaseResult::Status::Pass) continue;
    md << "\n## " << r.spec->name << "\n\n";
    if (r.status == CaseResult::Status::Error) {
      md << "Error: `" << r.message << "`\n";
      continue;
    }
    for (const CheckResult& c : r.checks) {
      md << "### " << c.spec->output << " (" << modeName(c.spec->mode)
         << "): " << (c.passed ? "ok" : "FAIL") << "\n\n"
         << c.summary << "\n\n";
      if (c.passed) continue;
      std::string stem = r.spec->name + "." + outputStem(c.spec->output);
      saveImage(folder / (stem + ".reference.png"), toDisplay(c.reference, c.display));
      saveImage(folder / (stem + ".result.png"), toDisplay(c.result, c.display));
      saveImage(folder / (stem + ".difference.png"), difference(c.result, c.reference));
      md << "| reference (golden) | result | difference |";
      if (!c.blockP.empty()) md << " failing blocks (adjusted p) |";
      md << "\n|---|---|---|" << (c.blockP.empty() ? "" : "---|") << "\n| ![](" << stem
         << ".reference.png) | ![](" << stem << ".result.png) | ![](" << stem
         << ".difference.png) |";
      if (!c.blockP.empty()) {
        saveImage(folder / (stem + ".pvalues.png"), pValueMap(c, c.result.width, c.result.height));
        md << " ![](" << stem << ".pvalues.png) |";
      }
      md << "\n\n";
      if (c.spec->mode == CheckMode::Statistical)
        md << "Statistical images are means over the seeds; in the p-value map red blocks have a "
              "Holm-adjusted p-value at most alpha = "
           << c.spec->alpha << ", grey ones shade with -log10 p.\n\n";
    }
  }
  writeFileAtomically(folder / "report.md", md.str());
}

}  // namespace guidegraph::cli
