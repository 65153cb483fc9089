#include "core/figures/reward_figures.h"

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/envs/taxi.h"
#include "core/formats/svg_heatmap.h"
#include "core/formats/svg_plot.h"
#include "core/formats/whole_file.h"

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

std::vector<bool> UnstableGreedy(const Matrix& table, const std::vector<PairInterval>& pairs) {
  Matrix lower = table, upper = table;
  std::vector<bool> has(static_cast<size_t>(table.rows()), false);
  for (const PairInterval& p : pairs) {
    if (p.state < 0 || p.state >= table.rows() || p.action < 0 || p.action >= table.cols()) continue;
    if (!std::isfinite(p.lower) || !std::isfinite(p.upper)) continue;
    lower(p.state, p.action) = p.lower;
    upper(p.state, p.action) = p.upper;
    has[static_cast<size_t>(p.state)] = true;
  }
  std::vector<bool> out(static_cast<size_t>(table.rows()), false);
  for (Eigen::Index s = 0; s < table.rows(); ++s) {
    if (!has[static_cast<size_t>(s)]) continue;
    Eigen::Index best = 0;
    table.row(s).maxCoeff(&best);
    for (Eigen::Index a = 0; a < table.cols(); ++a) {
      if (a != best && upper(s, a) >= lower(s, best)) out[static_cast<size_t>(s)] = true;
    }
  }
  return out;
}

std::vector<bool> VisitedPairFlags(Eigen::Index rows, Eigen::Index cols,
                                   const std::vector<std::pair<int32_t, int32_t>>& pairs) {
  std::vector<bool> flags(static_cast<size_t>(rows * cols), false);
  for (const auto& [s, a] : pairs) {
    if (s < 0 || s >= rows || a < 0 || a >= cols) continue;
    flags[static_cast<size_t>(s * cols + a)] = true;
  }
  return flags;
}

std::vector<bool> InferVisitedPairs(const Matrix& table) {
  const Eigen::Index rows = table.rows(), cols = table.cols();
  std::vector<bool> flags(static_cast<size_t>(rows * cols), true);
  std::map<double, int> tie_values;
  for (Eigen::Index s = 0; s < rows; ++s) {
    if (cols > 0 && table.row(s).minCoeff() == table.row(s).maxCoeff()) ++tie_values[table(s, 0)];
  }
  if (tie_values.empty()) return flags;
  double penalty = tie_values.begin()->first;
  int most = 0;
  for (const auto& [v, n] : tie_values) {
    if (n > most) {
      most = n;
      penalty = v;
    }
  }
  for (Eigen::Index s = 0; s < rows; ++s) {
    const bool tied = table.row(s).minCoeff() == table.row(s).maxCoeff();
    for (Eigen::Index a = 0; a < cols; ++a) {
      if (tied || table(s, a) == penalty) flags[static_cast<size_t>(s * cols + a)] = false;
    }
  }
  return flags;
}

absl::StatusOr<std::string> TaxiRewardSvg(const Matrix& r, const std::string& title,
                                          const std::string& source,
                                          const std::vector<bool>& unstable,
                                          const std::vector<bool>& visited_in) {
  if (r.rows() < taxi::kNumGridStates || r.cols() != taxi::kNumActions) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": reward table is ", r.rows(), " x ",
                                                   r.cols(), ", Taxi needs ", taxi::kNumStates,
                                                   " x ", taxi::kNumActions));
  }
  const std::vector<bool> visited = visited_in.empty() ? InferVisitedPairs(r) : visited_in;
  if (visited.size() != static_cast<size_t>(r.size())) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": ", visited.size(),
                                                   " visited flags for ", r.rows(), " x ",
                                                   r.cols(), " pairs"));
  }
  auto is_visited = [&](int32_t s, Eigen::Index a) {
    return visited[static_cast<size_t>(s * r.cols() + a)];
  };
  // The colour range: R over the visited grid pairs (the absorbing state is
  // not drawn), so an unvisited pair's penalty does not stretch the scale.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int32_t s = 0; s < taxi::kNumGridStates; ++s) {
    for (Eigen::Index a = 0; a < r.cols(); ++a) {
      if (!is_visited(s, a) || !std::isfinite(r(s, a))) continue;
      lo = std::min(lo, r(s, a));
      hi = std::max(hi, r(s, a));
    }
  }
  // Taxi-v3's map, one source of truth (core/envs/taxi.h): a wall east of
  // (row, col) is the edge x = col + 1 from y = row to row + 1.
  std::vector<formats::GridLine> walls;
  for (int32_t row = 0; row < taxi::kGridRows; ++row) {
    for (int32_t col = 0; col + 1 < taxi::kGridCols; ++col) {
      if (taxi::WallEast(row, col)) {
        walls.push_back({col + 1.0, static_cast<double>(row), col + 1.0, row + 1.0});
      }
    }
  }
  std::vector<std::string> landmarks(static_cast<size_t>(taxi::kGridRows * taxi::kGridCols));
  for (int32_t l = 0; l < taxi::kNumLandmarks; ++l) {
    const taxi::TaxiState at = taxi::Landmark(l);
    landmarks[static_cast<size_t>(at.row * taxi::kGridCols + at.col)] =
        std::string(1, taxi::LandmarkLetter(l));
  }
  static const char* const kPlaces[] = {"R", "G", "Y", "B", "taxi"};
  std::vector<formats::HeatmapPanel> panels;
  for (int32_t p = 0; p < 5; ++p) {
    for (int32_t d = 0; d < 4; ++d) {
      formats::HeatmapPanel panel;
      panel.title = absl::StrCat("passenger ", kPlaces[p], ", destination ", kPlaces[d]);
      panel.rows = taxi::kGridRows;
      panel.cols = taxi::kGridCols;
      panel.walls = walls;
      panel.corner_labels = landmarks;
      for (int32_t row = 0; row < taxi::kGridRows; ++row) {
        for (int32_t col = 0; col < taxi::kGridCols; ++col) {
          const int32_t s = taxi::Encode({row, col, p, d});
          Eigen::Index best = 0;
          const double v = r.row(s).maxCoeff(&best);
          panel.values.push_back(v);
          bool any_visited = false;
          for (Eigen::Index a = 0; a < r.cols(); ++a) any_visited = any_visited || is_visited(s, a);
          panel.unvisited.push_back(!any_visited);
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
          if (!unstable.empty()) {
            panel.hatched.push_back(!tie && static_cast<size_t>(s) < unstable.size() &&
                                    unstable[static_cast<size_t>(s)]);
          }
        }
      }
      panels.push_back(std::move(panel));
    }
  }
  formats::HeatmapOptions o;
  o.title = title.empty()
                ? (unstable.empty()
                       ? "Taxi reward: max_a R(s, a) and the greedy action (P pickup, D dropoff)"
                       : "Taxi reward: max_a R(s, a), greedy action; hatched: not settled by the "
                         "bootstrap intervals")
                : title;
  o.value_label = "max_a R(s,a)";
  o.columns = 4;
  o.panel_size = 160;
  if (lo < hi) {
    o.value_min = lo;
    o.value_max = hi;
  }
  o.unvisited_label = "state no demonstration visits (not on the colour scale)";
  o.hatched_label = unstable.empty() ? "" : "greedy action not settled by the bootstrap intervals";
  o.walls_label = "wall (R, G, Y, B: the landmarks)";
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
  if (req.interval_width != nullptr) {
    absl::StatusOr<RewardInterval> ends = EvaluateRewardInterval(m, *req.interval_width, qs, qa);
    if (!ends.ok()) return ends.status();
    values = Vector(ends->upper - ends->lower);
  }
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
                ? absl::StrCat(req.interval_width != nullptr ? "bootstrap interval width over ("
                                                             : "kNN reward over (",
                               req.x, ", ", req.y, "), samples overlaid")
                : req.title;
  o.value_label = req.interval_width != nullptr ? "upper - lower" : "R(s, a)";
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
  // As wide as the widest part (a long legend label widens a plot).
  int w = 720;
  const int h = 440;
  for (const std::string& part : parts) {
    const size_t at = part.find("width=\"");
    if (at != std::string::npos) w = std::max(w, std::atoi(part.c_str() + at + 7));
  }
  std::string out = absl::StrCat("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", w,
                                 "\" height=\"", h * parts.size(), "\">\n");
  for (size_t i = 0; i < parts.size(); ++i) {
    absl::StrAppend(&out, "<g transform=\"translate(0,", h * i, ")\">\n", parts[i], "</g>\n");
  }
  absl::StrAppend(&out, "</svg>\n");
  return out;
}

absl::Status WriteSvgFile(const std::string& svg, const std::string& path) {
  return formats::WriteWholeFile(svg, path);
}

}  // namespace crirl::figures
