#include "core/figures/reward_figures.h"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <cmath>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/envs/taxi.h"
#include "core/formats/svg_heatmap.h"
#include "core/formats/svg_plot.h"

namespace crirl::figures {
namespace {

// Column index of "state_<i>" / "action_<i>" in the joint (state, action) vector.
absl::StatusOr<int> Coordinate(const std::string& flag, const std::string& name, int state_dim,
                               int action_dim) {
  auto index = [&](const std::string& prefix, int dim) -> std::optional<int> {
    if (name.rfind(prefix, 0) != 0) return std::nullopt;
    int i = -1;
    const char* b = name.data() + prefix.size();
    const auto [p, ec] = std::from_chars(b, name.data() + name.size(), i);
    if (ec != std::errc() || p != name.data() + name.size() || i < 0 || i >= dim) {
      return std::nullopt;
    }
    return i;
  };
  if (auto i = index("state_", state_dim)) return *i;
  if (auto i = index("action_", action_dim)) return state_dim + *i;
  return absl::InvalidArgumentError(absl::StrCat(flag, ": \"", name, "\" is not state_0..state_",
                                                 state_dim - 1, " or action_0..action_",
                                                 action_dim - 1));
}

}  // namespace

bool IsTaxiShaped(Eigen::Index num_states, Eigen::Index num_actions) {
  return num_states >= taxi::kNumGridStates && num_states <= taxi::kNumStates &&
         num_actions == taxi::kNumActions;
}

absl::StatusOr<std::string> TaxiRewardSvg(const Matrix& r, const std::string& title,
                                          const std::string& source) {
  if (r.rows() < taxi::kNumGridStates || r.cols() != taxi::kNumActions) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": reward table is ", r.rows(), " x ",
                                                   r.cols(), ", Taxi needs ", taxi::kNumStates,
                                                   " x ", taxi::kNumActions));
  }
  static const char* const kPlaces[] = {"R", "G", "Y", "B", "taxi"};
  std::vector<formats::HeatmapPanel> panels;
  for (int32_t p = 0; p < 5; ++p) {
    for (int32_t d = 0; d < 4; ++d) {
      formats::HeatmapPanel panel;
      panel.title = absl::StrCat("passenger ", kPlaces[p], ", destination ", kPlaces[d]);
      panel.rows = panel.cols = 5;
      for (int32_t row = 0; row < 5; ++row) {
        for (int32_t col = 0; col < 5; ++col) {
          const int32_t s = taxi::Encode({row, col, p, d});
          Eigen::Index best = 0;
          const double v = r.row(s).maxCoeff(&best);
          panel.values.push_back(v);
          using G = formats::CellGlyph;
          const G glyphs[] = {G::kDown, G::kUp, G::kRight, G::kLeft, G::kText, G::kText};
          // No greedy action where every action has the same reward (an
          // unvisited state: the completion's penalty everywhere).
          const bool tie = r.row(s).minCoeff() == v;
          panel.glyphs.push_back(tie ? G::kNone : glyphs[best]);
          panel.texts.push_back(tie                       ? ""
                                : best == taxi::kPickup  ? "P"
                                : best == taxi::kDropoff ? "D"
                                                         : "");
        }
      }
      panels.push_back(std::move(panel));
    }
  }
  formats::HeatmapOptions o;
  o.title = title.empty()
                ? "Taxi reward: max_a R(s, a) and the greedy action (P pickup, D dropoff)"
                : title;
  o.value_label = "max_a R(s,a)";
  o.columns = 4;
  o.panel_size = 120;
  return formats::RenderSvgHeatmaps(panels, o);
}

absl::StatusOr<std::string> StateActionRewardSvg(const Matrix& table, const std::string& title,
                                                 int64_t max_cells) {
  if (table.size() == 0) return absl::InvalidArgumentError("reward table: empty");
  if (table.size() > max_cells) {
    return absl::InvalidArgumentError(absl::StrCat("reward table: ", table.rows(), " x ",
                                                   table.cols(), " cells exceed ", max_cells,
                                                   " for one heat map"));
  }
  formats::HeatmapPanel panel;
  panel.rows = static_cast<int>(table.rows());
  panel.cols = static_cast<int>(table.cols());
  panel.values.reserve(table.size());
  for (Eigen::Index s = 0; s < table.rows(); ++s) {
    for (Eigen::Index a = 0; a < table.cols(); ++a) panel.values.push_back(table(s, a));
  }
  panel.title = absl::StrCat(table.rows(), " states (rows, 0 at the top) x ", table.cols(),
                             " actions (columns)");
  formats::HeatmapOptions o;
  o.title = title.empty() ? "recovered reward R(s, a)" : title;
  o.value_label = "R(s, a)";
  o.columns = 1;
  o.panel_size = 420;
  return formats::RenderSvgHeatmaps({panel}, o);
}

absl::StatusOr<std::string> RewardSurfaceSvg(const KnnRewardModel& m, const SurfaceRequest& req) {
  const int ds = m.state_dim(), da = m.action_dim();
  absl::StatusOr<int> xi = Coordinate(req.x_flag, req.x, ds, da);
  if (!xi.ok()) return xi.status();
  absl::StatusOr<int> yi = Coordinate(req.y_flag, req.y, ds, da);
  if (!yi.ok()) return yi.status();
  if (*xi == *yi) {
    return absl::InvalidArgumentError(
        absl::StrCat(req.x_flag, " and ", req.y_flag, " name the same coordinate"));
  }
  if (req.resolution < 4 || req.resolution > 400) {
    return absl::InvalidArgumentError(
        absl::StrCat("resolution: ", req.resolution, " is outside [4, 400]"));
  }
  Matrix joint(m.num_support(), ds + da);
  joint << m.support_states(), m.support_actions();
  // Samples to overlay: the given ones, else the model's support.
  const Matrix& samples = req.samples.size() > 0 ? req.samples : joint;
  if (samples.cols() != ds + da) {
    return absl::InvalidArgumentError(absl::StrCat("samples: ", samples.cols(),
                                                   " columns, the model has ", ds, "+", da));
  }
  const Eigen::RowVectorXd mean = joint.colwise().mean();
  auto range = [&](int c) {
    double lo = joint.col(c).minCoeff(), hi = joint.col(c).maxCoeff();
    const double pad = hi > lo ? 0.05 * (hi - lo) : 0.5;
    return std::pair{lo - pad, hi + pad};
  };
  const auto [x_lo, x_hi] = range(*xi);
  const auto [y_lo, y_hi] = range(*yi);
  const int n = req.resolution;
  Matrix qs(n * n, ds), qa(n * n, da);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      Eigen::RowVectorXd q = mean;
      q(*xi) = x_lo + (c + 0.5) / n * (x_hi - x_lo);
      q(*yi) = y_hi - (r + 0.5) / n * (y_hi - y_lo);  // row 0 at the top
      qs.row(r * n + c) = q.head(ds);
      qa.row(r * n + c) = q.tail(da);
    }
  }
  absl::StatusOr<Vector> values = m.Evaluate(qs, qa);
  if (!values.ok()) return values.status();
  formats::HeatmapPanel panel;
  panel.rows = panel.cols = n;
  panel.values.assign(values->data(), values->data() + values->size());
  panel.x_min = x_lo;
  panel.x_max = x_hi;
  panel.y_min = y_lo;
  panel.y_max = y_hi;
  panel.x_label = req.x;
  panel.y_label = req.y;
  panel.title = ds + da > 2 ? "other coordinates at the support mean" : "";
  for (Eigen::Index i = 0; i < samples.rows(); ++i) {
    panel.points_x.push_back(samples(i, *xi));
    panel.points_y.push_back(samples(i, *yi));
  }
  formats::HeatmapOptions o;
  o.title = req.title.empty()
                ? absl::StrCat("kNN reward over (", req.x, ", ", req.y, "), samples overlaid")
                : req.title;
  o.value_label = "R(s, a)";
  o.panel_size = 420;
  o.columns = 1;
  return formats::RenderSvgHeatmaps({panel}, o);
}

absl::StatusOr<std::string> DiagnosticsSvg(const std::vector<double>& singular, int rank,
                                           const std::vector<double>& eigen) {
  std::vector<std::string> parts;
  auto plot = [&](const std::vector<double>& v, const std::string& what, const std::string& label,
                  bool log10, int cut) -> absl::Status {
    formats::PlotSeries s;
    s.label = label;
    for (size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i]) || (log10 && v[i] <= 0)) continue;
      s.x.push_back(static_cast<double>(i + 1));
      s.mean.push_back(log10 ? std::log10(v[i]) : v[i]);
    }
    if (s.x.empty()) return absl::OkStatus();
    std::vector<formats::PlotSeries> series = {s};
    if (cut >= 0) {
      // The rank cut: the `cut` largest singular values span the policy's
      // score space; the rest (below the tolerance) are ECO-Q's null space.
      formats::PlotSeries line;
      line.label = absl::StrCat("rank cut (rank ", cut, ")");
      line.dashed = true;
      const auto [lo, hi] = std::minmax_element(s.mean.begin(), s.mean.end());
      line.x = {cut + 0.5, cut + 0.5};
      line.mean = {*lo, *hi};
      series.push_back(std::move(line));
    }
    formats::PlotOptions o;
    o.title = what;
    o.x_label = "index";
    o.y_label = label;
    o.markers = true;
    absl::StatusOr<std::string> svg = formats::RenderSvgPlot(series, o);
    if (!svg.ok()) return svg.status();
    std::string body = *svg;
    if (body.rfind("<?xml", 0) == 0) body = body.substr(body.find('\n') + 1);
    parts.push_back(std::move(body));
    return absl::OkStatus();
  };
  if (absl::Status st = plot(singular, "ECO-Q: singular values of the score matrix (Alg. 4.1 step 2)",
                             "log10 singular value", true, rank);
      !st.ok()) {
    return st;
  }
  if (absl::Status st = plot(eigen,
                             "Hessian of the expected return w.r.t. theta: eigenvalues of the "
                             "selected reward",
                             "eigenvalue", false, -1);
      !st.ok()) {
    return st;
  }
  if (parts.empty()) {
    return absl::InvalidArgumentError(
        "the result has no singular values or Hessian eigenvalues");
  }
  const int w = 720, h = 440;
  std::string out = absl::StrCat("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", w,
                                 "\" height=\"", h * parts.size(), "\">\n");
  for (size_t i = 0; i < parts.size(); ++i) {
    absl::StrAppend(&out, "<g transform=\"translate(0,", h * i, ")\">\n", parts[i], "</g>\n");
  }
  absl::StrAppend(&out, "</svg>\n");
  return out;
}

absl::Status WriteSvgFile(const std::string& svg, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::NotFoundError(absl::StrCat(path, ": cannot create"));
  out << svg;
  out.flush();
  if (!out) return absl::InternalError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace crirl::figures
