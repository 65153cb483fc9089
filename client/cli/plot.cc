#include "client/cli/plot.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/cli/exit_codes.h"
#include "client/cli/trajectory_input.h"
#include "client/lib/client.h"
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/knn_reward.h"
#include "core/envs/taxi.h"
#include "core/formats/csv.h"
#include "core/formats/reward_model_json.h"
#include "core/formats/svg_plot.h"
#include "client/cli/remote_flags.h"
#include "core/formats/svg_heatmap.h"
#include "proto/convert/stored_result.h"

namespace crirl::cli {
namespace {

absl::StatusOr<client::JobResult> FetchResult(const RemoteFlags& remote, const std::string& job) {
  absl::StatusOr<std::unique_ptr<client::Client>> c = Connect(remote);
  if (!c.ok()) return c.status();
  absl::StatusOr<client::JobResult> r = (*c)->GetResult(job);
  if (!r.ok()) {
    const absl::Status st = ExplainTls(r.status(), remote);
    return absl::Status(st.code(), absl::StrCat("--job ", job, ": ", st.message()));
  }
  return r;
}

// One visited pair's bootstrap interval (issue 25), in reward-table units.
struct PairInterval {
  int32_t state = 0, action = 0;
  double lower = 0, upper = 0;
};

// Per state, whether its greedy action (the table's argmax) is unsettled by
// the bootstrap: some other action's interval (a fixed value for an
// unvisited pair) reaches the greedy pair's lower end. False for a state
// none of whose pairs has an interval.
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

// Column index of "state_<i>" / "action_<i>" in the joint (state, action) vector.
absl::StatusOr<int> Coordinate(const std::string& flag, const std::string& name, int state_dim, int action_dim) {
  auto index = [&](const std::string& prefix, int dim) -> std::optional<int> {
    if (name.rfind(prefix, 0) != 0) return std::nullopt;
    int i = -1;
    const char* b = name.data() + prefix.size();
    const auto [p, ec] = std::from_chars(b, name.data() + name.size(), i);
    if (ec != std::errc() || p != name.data() + name.size() || i < 0 || i >= dim) return std::nullopt;
    return i;
  };
  if (auto i = index("state_", state_dim)) return *i;
  if (auto i = index("action_", action_dim)) return state_dim + *i;
  return absl::InvalidArgumentError(absl::StrCat(flag, ": \"", name, "\" is not state_0..state_", state_dim - 1,
                                                 " or action_0..action_", action_dim - 1));
}

}  // namespace

absl::Status PlotCurvesCsv(const std::string& csv_path, const std::string& metric, const std::string& title,
                           const std::string& svg_path) {
  std::ifstream in(csv_path);
  if (!in) return absl::NotFoundError(absl::StrCat(csv_path, ": cannot open"));
  std::string line;
  int line_no = 0;
  int mean_col = -1, low_col = -1, high_col = -1;
  io::PlotSeries s;
  s.label = metric;
  std::vector<std::string> metrics;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string text(absl::StripAsciiWhitespace(line));
    if (text.empty() || text[0] == '#') continue;
    std::vector<std::string> fields = absl::StrSplit(text, ',');
    if (mean_col < 0) {
      for (size_t c = 0; c < fields.size(); ++c) {
        if (absl::EndsWith(fields[c], "_mean")) metrics.push_back(fields[c].substr(0, fields[c].size() - 5));
        if (fields[c] == metric + "_mean") mean_col = static_cast<int>(c);
        if (fields[c] == metric + "_ci_low") low_col = static_cast<int>(c);
        if (fields[c] == metric + "_ci_high") high_col = static_cast<int>(c);
      }
      if (fields.empty() || fields[0] != "iteration" || mean_col < 0) {
        return absl::InvalidArgumentError(absl::StrCat(csv_path, ":", line_no, ": no column ", metric,
                                                       "_mean in an eval curves header (metrics: ",
                                                       absl::StrJoin(metrics, ", "), ")"));
      }
      continue;
    }
    double v[4];
    const int cols[4] = {0, mean_col, low_col, high_col};
    for (int k = 0; k < 4; ++k) {
      if (cols[k] < 0) { v[k] = std::nan(""); continue; }
      if (cols[k] >= static_cast<int>(fields.size()) ||
          std::from_chars(fields[cols[k]].data(), fields[cols[k]].data() + fields[cols[k]].size(), v[k]).ec != std::errc() ||
          !std::isfinite(v[k])) {
        return absl::InvalidArgumentError(absl::StrCat(csv_path, ":", line_no, ":", cols[k] + 1, ": not a finite number"));
      }
    }
    s.x.push_back(v[0]);
    s.mean.push_back(v[1]);
    if (low_col >= 0 && high_col >= 0) {
      s.lower.push_back(v[2]);
      s.upper.push_back(v[3]);
    }
  }
  if (s.x.empty()) return absl::InvalidArgumentError(absl::StrCat(csv_path, ": no data rows"));
  io::PlotOptions o;
  o.title = title.empty() ? absl::StrCat("learning curve: ", metric, " (mean, 95% interval)") : title;
  o.x_label = "iteration";
  o.y_label = metric;
  return io::WriteSvgPlot({s}, o, svg_path);
}

struct PlotState final : CommandGroup {
  CLI::App *taxi = nullptr, *surface = nullptr, *curves = nullptr, *diagnostics = nullptr;
  std::string table, model, job, result, curves_csv, trajectories, out, metric = "return", title;
  std::string x = "state_0", y = "action_0";
  RemoteFlags remote;  // --job
  int resolution = 60;
  bool interval_width = false;  // plot surface: the bootstrap interval's width
  TrajectoryInputArgs input;

  void AddJob(CLI::App* app) {
    app->add_option("--job", job, "a finished job's id (with --server)");
    AddRemoteFlags(app, &remote, "crirl_server address");
  }

  int RunTaxi() const {
    if (int(!table.empty()) + int(!job.empty()) + int(!result.empty()) != 1) {
      return Fail(absl::InvalidArgumentError("plot taxi: give exactly one of --table, --job, --result"));
    }
    Matrix r;
    // Bootstrap intervals (issue 25) of the result, in table units (the
    // completion subtracts summary.completion.shift from every entry).
    std::vector<PairInterval> intervals;
    if (!table.empty()) {
      absl::StatusOr<Matrix> t = io::ReadStateFeatures(table, taxi::kNumStates);
      if (!t.ok()) return Fail(t.status());
      r = std::move(*t);
    } else if (!result.empty()) {
      std::ifstream in(result);
      if (!in) return Fail(absl::NotFoundError(absl::StrCat(result, ": cannot open")));
      const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
      if (j.is_discarded() || !j.contains("reward_table") || !j["reward_table"].is_array()) {
        return Fail(absl::InvalidArgumentError(absl::StrCat(
            result, ": not a finite crirl result with a \"reward_table\" (solve with --num-states "
                    "and --num-actions)")));
      }
      const nlohmann::json& rows = j["reward_table"];
      r.resize(static_cast<Eigen::Index>(rows.size()),
               rows.empty() || !rows[0].is_array() ? 0 : static_cast<Eigen::Index>(rows[0].size()));
      for (Eigen::Index s = 0; s < r.rows(); ++s) {
        for (Eigen::Index a = 0; a < r.cols(); ++a) {
          const nlohmann::json& row = rows[static_cast<size_t>(s)];
          const nlohmann::json v = row.is_array() && a < static_cast<Eigen::Index>(row.size())
                                       ? row[static_cast<size_t>(a)] : nlohmann::json(nullptr);
          r(s, a) = v.is_number() ? v.get<double>() : std::nan("");
        }
      }
      double shift = 0.0;
      if (j.contains("summary") && j["summary"].contains("completion")) {
        shift = j["summary"]["completion"].value("shift", 0.0);
      }
      if (j.contains("bootstrap") && j["bootstrap"].contains("pairs")) {
        for (const nlohmann::json& p : j["bootstrap"]["pairs"]) {
          if (!p.value("lower", nlohmann::json()).is_number() ||
              !p.value("upper", nlohmann::json()).is_number()) {
            continue;
          }
          intervals.push_back({p.value("state", -1), p.value("action", -1),
                               p["lower"].get<double>() - shift, p["upper"].get<double>() - shift});
        }
      }
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      r = std::move(res->table);
      const nlohmann::json summary =
          nlohmann::json::parse(res->header.diagnostics().summary_json(), nullptr, false);
      double shift = 0.0;
      if (!summary.is_discarded() && summary.contains("completion")) {
        shift = summary["completion"].value("shift", 0.0);
      }
      for (const v1::BootstrapInterval& p : res->header.bootstrap().pairs()) {
        intervals.push_back({p.state(), p.action(), p.lower() - shift, p.upper() - shift});
      }
    }
    if (r.rows() < taxi::kNumGridStates || r.cols() != taxi::kNumActions) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(table.empty() ? "--job" : "--table", ": reward table is ",
                                                          r.rows(), " x ", r.cols(), ", Taxi needs ", taxi::kNumStates,
                                                          " x ", taxi::kNumActions)));
    }
    const std::vector<bool> unstable =
        intervals.empty() ? std::vector<bool>() : UnstableGreedy(r, intervals);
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
            panel.texts.push_back(tie ? "" : best == taxi::kPickup ? "P" : best == taxi::kDropoff ? "D" : "");
            if (!unstable.empty()) panel.hatched.push_back(!tie && unstable[static_cast<size_t>(s)]);
          }
        }
        panels.push_back(std::move(panel));
      }
    }
    formats::HeatmapOptions o;
    o.title = title.empty() ? (unstable.empty()
                                   ? "Taxi reward: max_a R(s, a) and the greedy action (P pickup, D dropoff)"
                                   : "Taxi reward: max_a R(s, a), greedy action; hatched: not settled by the "
                                     "bootstrap intervals")
                            : title;
    o.value_label = "max_a R(s,a)";
    o.columns = 4;
    o.panel_size = 120;
    if (absl::Status st = formats::WriteSvgHeatmaps(panels, o, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

  int RunSurface() const {
    if (model.empty() == job.empty()) return Fail(absl::InvalidArgumentError("plot surface: give exactly one of --model, --job"));
    absl::StatusOr<KnnRewardModel> m = absl::UnknownError("");
    // --interval-width: the support points' bootstrap ends (issue 25).
    std::optional<BootstrapIntervals> bootstrap;
    if (!model.empty()) {
      m = io::ReadRewardModelJson(model);
      if (interval_width) {
        std::ifstream in(model);
        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
        if (!j.is_discarded() && j.contains("bootstrap") && j["bootstrap"].contains("support")) {
          const nlohmann::json& support = j["bootstrap"]["support"];
          BootstrapIntervals b;
          b.lower.resize(static_cast<Eigen::Index>(support.size()));
          b.upper.resize(b.lower.size());
          for (size_t i = 0; i < support.size(); ++i) {
            const nlohmann::json lo = support[i].value("lower", nlohmann::json());
            const nlohmann::json hi = support[i].value("upper", nlohmann::json());
            b.lower(static_cast<Eigen::Index>(i)) = lo.is_number() ? lo.get<double>() : std::nan("");
            b.upper(static_cast<Eigen::Index>(i)) = hi.is_number() ? hi.get<double>() : std::nan("");
          }
          bootstrap = std::move(b);
        }
      }
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      if (!res->header.has_continuous_model()) {
        return Fail(absl::InvalidArgumentError(absl::StrCat("--job ", job, ": a finite job (use plot taxi)")));
      }
      m = convert::ToKnnRewardModel(res->header.continuous_model());
      if (res->header.has_bootstrap()) bootstrap = convert::FromBootstrapProto(res->header.bootstrap());
    }
    if (!m.ok()) return Fail(m.status());
    if (interval_width && !bootstrap.has_value()) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(
          "--interval-width: ", model.empty() ? "--job " + job : model,
          " has no bootstrap intervals (solve with --bootstrap N)")));
    }
    const int ds = m->state_dim(), da = m->action_dim();
    absl::StatusOr<int> xi = Coordinate("--x", x, ds, da), yi = Coordinate("--y", y, ds, da);
    if (!xi.ok()) return Fail(xi.status());
    if (!yi.ok()) return Fail(yi.status());
    if (*xi == *yi) return Fail(absl::InvalidArgumentError("--x and --y name the same coordinate"));
    Matrix joint(m->num_support(), ds + da);
    joint << m->support_states(), m->support_actions();
    // Samples to overlay: the given trajectories, else the model's support.
    Matrix samples = joint;
    if (!trajectories.empty()) {
      absl::StatusOr<formats::TrajectoryData> data = ReadTrajectoryInput(trajectories, input);
      if (!data.ok()) return Fail(data.status());
      if (formats::IsFinite(*data)) return Fail(absl::InvalidArgumentError("--trajectories: finite data"));
      const auto& c = std::get<ContinuousDataset>(*data);
      if (c.state_dim != ds || c.action_dim != da) {
        return Fail(absl::InvalidArgumentError(absl::StrCat("--trajectories: ", c.state_dim, "+", c.action_dim,
                                                            " dimensions, the model has ", ds, "+", da)));
      }
      samples.resize(c.NumSteps(), ds + da);
      samples << c.StackedStates(), c.StackedActions();
    }
    const Eigen::RowVectorXd mean = joint.colwise().mean();
    auto range = [&](int c) {
      double lo = joint.col(c).minCoeff(), hi = joint.col(c).maxCoeff();
      const double pad = hi > lo ? 0.05 * (hi - lo) : 0.5;
      return std::pair{lo - pad, hi + pad};
    };
    const auto [x_lo, x_hi] = range(*xi);
    const auto [y_lo, y_hi] = range(*yi);
    const int n = resolution;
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
    absl::StatusOr<Vector> values = m->Evaluate(qs, qa);
    if (!values.ok()) return Fail(values.status());
    if (interval_width) {
      absl::StatusOr<RewardInterval> ends = EvaluateRewardInterval(*m, *bootstrap, qs, qa);
      if (!ends.ok()) return Fail(ends.status());
      values = Vector(ends->upper - ends->lower);
    }
    formats::HeatmapPanel panel;
    panel.rows = panel.cols = n;
    panel.values.assign(values->data(), values->data() + values->size());
    panel.x_min = x_lo;
    panel.x_max = x_hi;
    panel.y_min = y_lo;
    panel.y_max = y_hi;
    panel.x_label = x;
    panel.y_label = y;
    panel.title = ds + da > 2 ? "other coordinates at the support mean" : "";
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
      panel.points_x.push_back(samples(i, *xi));
      panel.points_y.push_back(samples(i, *yi));
    }
    formats::HeatmapOptions o;
    o.title = title.empty() ? absl::StrCat(interval_width ? "bootstrap interval width over ("
                                                          : "kNN reward over (",
                                           x, ", ", y, "), samples overlaid")
                            : title;
    o.value_label = interval_width ? "upper - lower" : "R(s, a)";
    o.panel_size = 420;
    o.columns = 1;
    if (absl::Status st = formats::WriteSvgHeatmaps({panel}, o, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

  int RunCurves() const {
    if (absl::Status st = PlotCurvesCsv(curves_csv, metric, title, out); !st.ok()) return Fail(st);
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }

  int RunDiagnostics() const {
    if (result.empty() == job.empty()) return Fail(absl::InvalidArgumentError("plot diagnostics: give exactly one of --result, --job"));
    std::vector<double> singular, eigen;
    if (!result.empty()) {
      std::ifstream in(result);
      if (!in) return Fail(absl::NotFoundError(absl::StrCat(result, ": cannot open")));
      nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
      if (j.is_discarded() || !j.contains("summary")) {
        return Fail(absl::InvalidArgumentError(absl::StrCat(result, ": not a crirl result JSON (no \"summary\")")));
      }
      const nlohmann::json& s = j["summary"];
      auto take = [](const nlohmann::json& a, std::vector<double>* out) {
        if (!a.is_array()) return;
        for (const auto& v : a) out->push_back(v.is_number() ? v.get<double>() : std::nan(""));
      };
      if (s.contains("eco_q")) take(s["eco_q"].value("singular_values", nlohmann::json()), &singular);
      if (s.contains("reward_diagnostics")) take(s["reward_diagnostics"].value("hessian_eigenvalues", nlohmann::json()), &eigen);
    } else {
      absl::StatusOr<client::JobResult> res = FetchResult(remote, job);
      if (!res.ok()) return Fail(res.status());
      const v1::Diagnostics& d = res->header.diagnostics();
      singular.assign(d.singular_values().begin(), d.singular_values().end());
      eigen.assign(d.hessian_eigenvalues().begin(), d.hessian_eigenvalues().end());
    }
    std::vector<std::string> parts;
    auto plot = [&](const std::vector<double>& v, const std::string& what, const std::string& label, bool log10) -> absl::Status {
      io::PlotSeries s;
      s.label = label;
      for (size_t i = 0; i < v.size(); ++i) {
        if (!std::isfinite(v[i]) || (log10 && v[i] <= 0)) continue;
        s.x.push_back(static_cast<double>(i + 1));
        s.mean.push_back(log10 ? std::log10(v[i]) : v[i]);
      }
      if (s.x.empty()) return absl::OkStatus();
      io::PlotOptions o;
      o.title = what;
      o.x_label = "index";
      o.y_label = label;
      o.markers = true;
      absl::StatusOr<std::string> svg = io::RenderSvgPlot({s}, o);
      if (!svg.ok()) return svg.status();
      std::string body = *svg;
      if (body.rfind("<?xml", 0) == 0) body = body.substr(body.find('\n') + 1);
      parts.push_back(std::move(body));
      return absl::OkStatus();
    };
    if (absl::Status st = plot(singular, "ECO-Q: singular values of the score matrix (Alg. 4.1 step 2)", "log10 singular value", true); !st.ok()) return Fail(st);
    if (absl::Status st = plot(eigen, "Hessian of the expected return w.r.t. theta: eigenvalues of the selected reward", "eigenvalue", false); !st.ok()) return Fail(st);
    if (parts.empty()) return Fail(absl::InvalidArgumentError("the result has no singular values or Hessian eigenvalues"));
    std::ofstream f(out, std::ios::binary | std::ios::trunc);
    if (!f) return Fail(absl::NotFoundError(absl::StrCat(out, ": cannot create")));
    const int w = 720, h = 440;
    f << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h * parts.size() << "\">\n";
    for (size_t i = 0; i < parts.size(); ++i) {
      f << "<g transform=\"translate(0," << h * i << ")\">\n" << parts[i] << "</g>\n";
    }
    f << "</svg>\n";
    f.flush();
    if (!f) return Fail(absl::InternalError(absl::StrCat(out, ": write failed")));
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }
};

std::unique_ptr<CommandGroup> AddPlotCommands(CLI::App& app) {
  auto state = std::make_unique<PlotState>();
  PlotState& s = *state;
  CLI::App* plot = app.add_subcommand("plot", "SVG pictures: Taxi reward maps, reward surfaces, learning curves, diagnostics");
  plot->require_subcommand(1);
  s.taxi = s.Runs(plot->add_subcommand("taxi", "Taxi reward heat maps with the greedy policy's arrows"),
                  [&s] { return s.RunTaxi(); });
  s.taxi->add_option("--table", s.table, "reward table CSV (state,a0..a5)");
  s.taxi->add_option("--result", s.result,
                     "finite result JSON (crirl solve --out); with --bootstrap intervals, cells whose "
                     "greedy action they do not settle are hatched");
  s.AddJob(s.taxi);
  s.surface = s.Runs(
      plot->add_subcommand("surface", "a continuous reward over a 2-D slice, samples overlaid"),
      [&s] { return s.RunSurface(); });
  s.surface->add_option("--model", s.model, "kNN reward model or continuous result JSON");
  s.surface->add_flag("--interval-width", s.interval_width,
                      "draw the bootstrap interval's width (upper - lower of the kNN extension of "
                      "the support intervals) instead of the reward; needs a result with --bootstrap");
  s.AddJob(s.surface);
  s.surface->add_option("--x", s.x, "horizontal coordinate: state_<i> or action_<i>")->capture_default_str();
  s.surface->add_option("--y", s.y, "vertical coordinate")->capture_default_str();
  s.surface->add_option("--trajectories", s.trajectories, "samples to overlay (default: the model's support)");
  AddTrajectoryInput(s.surface, &s.input);
  s.surface->add_option("--resolution", s.resolution, "grid cells per side")->capture_default_str()->check(CLI::Range(4, 400));
  s.curves = s.Runs(plot->add_subcommand("curves", "learning curves of crirl eval (curves.csv)"),
                    [&s] { return s.RunCurves(); });
  s.curves->add_option("--curves", s.curves_csv, "crirl eval's DIR/curves.csv")->required();
  s.curves->add_option("--metric", s.metric, "metric to plot (return, kl, k, success, ...)")->capture_default_str();
  s.diagnostics = s.Runs(
      plot->add_subcommand("diagnostics", "ECO-Q singular values and Hessian eigenvalues of a result"),
      [&s] { return s.RunDiagnostics(); });
  s.diagnostics->add_option("--result", s.result, "result JSON (crirl solve --out or crirl result)");
  s.AddJob(s.diagnostics);
  for (CLI::App* sub : {s.taxi, s.surface, s.curves, s.diagnostics}) {
    sub->add_option("--out", s.out, "SVG file to write")->required();
    sub->add_option("--title", s.title, "figure title");
  }
  return state;
}


}  // namespace crirl::cli
