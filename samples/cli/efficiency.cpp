#include "efficiency.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "guidegraph/image_io.h"

namespace guidegraph::cli {

double efficiencyOver(double baselineRelMse, double relMse, double timeRatio) {
  if (!(relMse > 0.0) || !(timeRatio > 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return baselineRelMse / relMse / timeRatio;
}

double medianRatio(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> ratios;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    if (b[i] > 0.0 && std::isfinite(a[i] / b[i])) ratios.push_back(a[i] / b[i]);
  if (ratios.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(ratios.begin(), ratios.end());
  size_t n = ratios.size();
  return n % 2 ? ratios[n / 2] : 0.5 * (ratios[n / 2 - 1] + ratios[n / 2]);
}

double mean(const std::vector<double>& values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / double(values.size());
}

double studentT95(size_t dof) {
  // Two-sided 95% (the 0.975 quantile); beyond 30 degrees of freedom the normal's 1.96 is
  // within 2%.
  static const double table[] = {0,     12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365,
                                 2.306, 2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
                                 2.120, 2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069,
                                 2.064, 2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  if (dof == 0) return std::numeric_limits<double>::infinity();
  return dof <= 30 ? table[dof] : 1.96;
}

MeanInterval meanInterval95(const std::vector<double>& values) {
  MeanInterval r;
  r.n = values.size();
  if (values.empty()) {
    r.mean = r.low = r.high = std::numeric_limits<double>::quiet_NaN();
    return r;
  }
  r.mean = mean(values);
  if (r.n == 1) {
    r.low = r.high = r.mean;
    return r;
  }
  double squares = 0.0;
  for (double v : values) squares += (v - r.mean) * (v - r.mean);
  double halfWidth = studentT95(r.n - 1) * std::sqrt(squares / double(r.n - 1) / double(r.n));
  r.low = r.mean - halfWidth;
  r.high = r.mean + halfWidth;
  return r;
}

std::string equalTimeVerdict(const MeanInterval& e) {
  if (!std::isfinite(e.mean)) return "not measured";
  if (e.n <= 1)
    return e.mean > 1.0 ? "pays at equal time (one run)" : "loses at equal time (one run)";
  if (e.low > 1.0) return "pays at equal time";
  if (e.high < 1.0) return "loses at equal time";
  return "even within noise";
}

std::string formatInterval(const MeanInterval& m) {
  char text[96];
  if (m.n > 1)
    std::snprintf(text, sizeof text, "%.2f [%.2f, %.2f]", m.mean, m.low, m.high);
  else
    std::snprintf(text, sizeof text, "%.2f", m.mean);
  return text;
}

void writeEfficiencyTable(std::ostream& md, uint32_t frames, uint32_t seeds,
                          const std::vector<Efficiency>& rows) {
  md << "\nEfficiency at equal time, (relMSE x ms) of the baseline over this configuration's: "
     << "relMSE the mean of " << frames << " 1-spp frames, ms the median ratio of frames "
     << "timed back to back; mean and 95% interval over " << seeds << " seed(s).\n\n"
     << "| config | over | efficiency | relMSE baseline/this | frame this/baseline | verdict |\n"
     << "|---|---|---|---|---|---|\n";
  for (const Efficiency& e : rows) {
    if (e.config == e.baseline) continue;
    md << "| " << e.config << " | " << e.baseline << " | " << formatInterval(e.efficiency) << " | "
       << formatInterval(e.relMseGain) << " | " << formatInterval(e.timeRatio) << " | "
       << equalTimeVerdict(e.efficiency) << " |\n";
  }
}

// The report's first section: in words, whether each configuration pays at equal time.
void writeEqualTimeSummary(std::ostream& md, const std::string& deviceName,
                           const std::vector<Efficiency>& rows) {
  md << "\n## Equal time\n\nOn " << deviceName
     << ", each configuration's efficiency over its baseline ((relMSE x ms) of the baseline "
        "over its own; above 1 it has less error in the same time):\n\n";
  for (const Efficiency& e : rows) {
    if (e.config == e.baseline) continue;
    char line[320];
    std::snprintf(line, sizeof line,
                  "- %s, %s: efficiency %s over %s: %s (relMSE %.2fx lower, frame %.2fx).\n",
                  e.scene.c_str(), e.config.c_str(), formatInterval(e.efficiency).c_str(),
                  e.baseline.c_str(), equalTimeVerdict(e.efficiency).c_str(), e.relMseGain.mean,
                  e.timeRatio.mean);
    md << line;
  }
}

void writeEfficiencyCsv(const std::filesystem::path& file, const std::vector<Efficiency>& rows) {
  std::ostringstream csv;
  csv << "scene,config,baseline,seeds,efficiency,efficiency_low,efficiency_high,relmse_gain,"
         "time_ratio\n";
  for (const Efficiency& e : rows) {
    csv << e.scene << "," << e.config << "," << e.baseline << "," << e.efficiency.n << ","
        << e.efficiency.mean << "," << e.efficiency.low << "," << e.efficiency.high << ","
        << e.relMseGain.mean << "," << e.timeRatio.mean << "\n";
  }
  writeFileAtomically(file, csv.str());
}

}  // namespace guidegraph::cli
