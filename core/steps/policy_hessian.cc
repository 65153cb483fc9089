// Over 500 lines by choice: the Hessian estimator (2.39) has a per-episode
// form and a structured per-state form (issue 13) that must give the same
// numbers; they are kept side by side so that each term of one can be
// checked against the other.
#include "core/steps/policy_hessian.h"

#include <cmath>
#include <map>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace crirl {

ScoreMatrix ComputeScores(const BoltzmannPolicy& policy, ConstVectorRef theta,
                          const VisitedPairs& pairs) {
  ScoreMatrix out;
  const int32_t nf = policy.num_features();
  const int32_t na = policy.num_actions();
  for (int32_t f = 0; f < nf; ++f) {
    bool used = false;
    for (int32_t s : pairs.states()) used = used || policy.features()(s, f) != 0.0;
    if (used) out.active_features.push_back(f);
  }
  const int32_t nfa = static_cast<int32_t>(out.active_features.size());
  for (int32_t a = 0; a < na; ++a)
    for (int32_t f : out.active_features) out.active_params.push_back(a * nf + f);
  // Row j is kron(c_j, zeta_s) on the active features: only the state's
  // nonzero features are written (the rest of the row stays 0), since the
  // column-major rows are strided by |D| (a dense row fill was most of this
  // function for Taxi's 5-of-40 indicator features).
  out.scores.setZero(pairs.size(), na * nfa);
  out.action_score.resize(pairs.size());
  out.action_hessian.resize(pairs.size());
  std::vector<int32_t> nz_index;
  std::vector<double> nz_value;
  for (int32_t j = 0; j < pairs.size(); ++j) {
    const int32_t s = pairs.state(j);
    if (j == 0 || s != pairs.state(j - 1)) {
      nz_index.clear();
      nz_value.clear();
      for (int32_t i = 0; i < nfa; ++i) {
        const double z = policy.features()(s, out.active_features[i]);
        if (z == 0.0) continue;
        nz_index.push_back(i);
        nz_value.push_back(z);
      }
    }
    policy.ActionFactors(theta, s, pairs.action(j), &out.action_score[j],
                         &out.action_hessian[j]);
    const int32_t nnz = static_cast<int32_t>(nz_index.size());
    for (int32_t a = 0; a < na; ++a) {
      const double c = out.action_score[j](a);
      for (int32_t p = 0; p < nnz; ++p) out.scores(j, a * nfa + nz_index[p]) = c * nz_value[p];
    }
  }
  return out;
}

HessianEstimator HessianEstimator::Prepare(const BoltzmannPolicy& policy,
                                           const VisitedPairs& pairs,
                                           const FiniteDataset& dataset,
                                           const ScoreMatrix& scores) {
  HessianEstimator est;
  est.scores_ = &scores;
  est.num_actions_ = policy.num_actions();
  const int32_t n_ep = static_cast<int32_t>(dataset.episodes.size());
  est.k_ = static_cast<int32_t>(scores.scores.cols());
  est.num_active_features_ = static_cast<int32_t>(scores.active_features.size());
  // Pairs are sorted by (state, action): each visited state's pairs are a
  // contiguous range.
  const int32_t num_pairs = pairs.size();
  est.pair_vstate_.resize(num_pairs);
  est.state_begin_.clear();
  for (int32_t j = 0; j < num_pairs; ++j) {
    if (j == 0 || pairs.state(j) != pairs.state(j - 1))
      est.state_begin_.push_back(j);
    est.pair_vstate_[j] = static_cast<int32_t>(est.state_begin_.size()) - 1;
  }
  est.state_begin_.push_back(num_pairs);
  const int32_t num_vstates = static_cast<int32_t>(est.state_begin_.size()) - 1;
  est.feature_begin_.assign(1, 0);
  for (int32_t v = 0; v < num_vstates; ++v) {
    const int32_t s = pairs.state(est.state_begin_[v]);
    for (int32_t i = 0; i < est.num_active_features_; ++i) {
      const double z = policy.features()(s, scores.active_features[i]);
      if (z == 0.0) continue;
      est.feature_index_.push_back(i);
      est.feature_value_.push_back(z);
    }
    est.feature_begin_.push_back(static_cast<int32_t>(est.feature_index_.size()));
  }
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(dataset.NumSteps()));
  for (int32_t e = 0; e < n_ep; ++e)
    for (const Step& st : dataset.episodes[e].steps)
      trip.emplace_back(pairs.Find(st.state, st.action), e, 1.0);
  est.counts_.resize(num_pairs, n_ep);
  est.counts_.setFromTriplets(trip.begin(), trip.end());  // sums duplicates
  est.counts_.makeCompressed();
  // g_e = sum_t grad log pi = S^T c_e, accumulated from the factors of
  // S's rows (row j = kron(c_j, zeta_s), nonzero only on the state's
  // features) instead of a transposed copy of S times the counts: the same
  // products (c_j(a) zeta_s(f)) n_je, summed over j in the same order, so
  // the same numbers, without reading S's zeros.
  est.g_.setZero(est.k_, n_ep);
  const int32_t nfa = est.num_active_features_;
  for (int32_t e = 0; e < n_ep; ++e) {
    double* g = est.g_.col(e).data();
    for (SparseMatrix::InnerIterator it(est.counts_, e); it; ++it) {
      const int32_t j = static_cast<int32_t>(it.row());
      const double n_je = it.value();
      const int32_t v = est.pair_vstate_[j];
      const int32_t f0 = est.feature_begin_[v], f1 = est.feature_begin_[v + 1];
      const Vector& c = scores.action_score[j];
      for (int32_t a = 0; a < est.num_actions_; ++a) {
        double* ga = g + static_cast<Eigen::Index>(a) * nfa;
        for (int32_t p = f0; p < f1; ++p)
          ga[est.feature_index_[p]] += (c(a) * est.feature_value_[p]) * n_je;
      }
    }
  }
  est.gamma_ = pairs.discounted_visits();
  return est;
}

absl::StatusOr<HessianEstimator> HessianEstimator::Create(
    const BoltzmannPolicy& policy, const VisitedPairs& pairs, const FiniteDataset& dataset,
    const ScoreMatrix& scores, int64_t max_cached_doubles, const ProgressCallback& progress,
    HessianConstruction construction) {
  HessianEstimator est = Prepare(policy, pairs, dataset, scores);
  const int32_t n_ep = est.num_episodes_from_counts();
  const bool cache = n_ep > 0 && static_cast<int64_t>(est.k_) * est.k_ * n_ep <= max_cached_doubles;
  if (construction == HessianConstruction::kStructured) {
    est.structured_ = true;
    CRIRL_RETURN_IF_ERROR(
        est.StructuredEpisodeNorms(cache ? SubProgress(progress, 0.0, 0.5) : progress));
    if (cache) {
      CRIRL_RETURN_IF_ERROR(est.FormEpisodeMatrices(SubProgress(progress, 0.5, 1.0), 64,
                                                    "caching episode ", /*cache=*/true,
                                                    /*norms=*/false));
    }
  } else {
    CRIRL_RETURN_IF_ERROR(
        est.FormEpisodeMatrices(progress, 16, "episode ", cache, /*norms=*/true));
  }
  est.FinishBaseline();
  return est;
}

absl::Status HessianEstimator::FormEpisodeMatrices(const ProgressCallback& progress,
                                                   int32_t poll_every, const char* label,
                                                   bool cache, bool norms) {
  const int32_t n_ep = num_episodes_from_counts();
  if (norms) {
    trace_m_.resize(n_ep);
    w_.resize(n_ep);
  }
  Matrix m_all;
  if (cache) m_all.resize(static_cast<Eigen::Index>(k_) * k_, n_ep);
  for (int32_t e = 0; e < n_ep; ++e) {
    if (e % poll_every == 0) {
      CRIRL_RETURN_IF_ERROR(ReportProgress(
          progress, {"hessian", static_cast<double>(e) / n_ep,
                     absl::StrCat(label, e, " of ", n_ep)}));
    }
    const Matrix m = BuildEpisodeMatrix(e);
    if (norms) {
      trace_m_(e) = m.trace();
      w_(e) = m.squaredNorm();
    }
    if (cache) m_all.col(e) = Eigen::Map<const Vector>(m.data(), m.size());
  }
  m_all_ = std::move(m_all);
  return absl::OkStatus();
}

absl::Status HessianEstimator::StructuredEpisodeNorms(const ProgressCallback& progress) {
  const int32_t n_ep = num_episodes_from_counts();
  const int32_t na = num_actions_;
  const int32_t nfa = num_active_features_;
  const int32_t nsym = na * (na + 1) / 2;
  const int32_t num_vstates = static_cast<int32_t>(state_begin_.size()) - 1;
  trace_m_.resize(n_ep);
  w_.resize(n_ep);
  // ||B_e||^2 for B_e = sum_s kron(m_s, z_s z_s^T) is
  //   sum_{s, s'} <m_s, m_s'>_F (z_s^T z_s')^2.
  // Disjoint feature supports (tabular features): only s = s' terms.
  // Otherwise per episode the cheaper of (a) accumulating the blocks
  // sum_s m_s(b, d) z_s z_s^T on the feature supports (sum_s nnz(z_s)^2
  // updates of |A|(|A|+1)/2 numbers) and (b) the Gram form with
  // K_e = Z_e Z_e^T (q^2 inner products, q = states in the episode).
  std::vector<int32_t> owner(nfa, -1);
  bool disjoint = true;
  for (int32_t v = 0; v < num_vstates && disjoint; ++v) {
    for (int32_t p = feature_begin_[v]; p < feature_begin_[v + 1]; ++p) {
      int32_t& o = owner[feature_index_[p]];
      if (o >= 0 && o != v) {
        disjoint = false;
        break;
      }
      o = v;
    }
  }
  constexpr int64_t kMaxAccumulatorDoubles = int64_t{1} << 22;
  const bool use_accumulator =
      !disjoint && static_cast<int64_t>(nfa) * nfa * nsym <= kMaxAccumulatorDoubles;
  std::vector<double> acc(use_accumulator ? static_cast<size_t>(nfa) * nfa * nsym : 0, 0.0);
  std::vector<char> touched_mark(use_accumulator ? static_cast<size_t>(nfa) * nfa : 0, 0);
  std::vector<int32_t> touched;
  // Per episode: visited-state indices and symmetric vec(m_s) (off-diagonal
  // entries scaled by sqrt(2), so dot products are Frobenius products).
  std::vector<int32_t> ep_states;
  Matrix ep_m(nsym, 0);
  Matrix ms(na, na);
  Vector u(na);
  const double sqrt2 = std::sqrt(2.0);
  for (int32_t e = 0; e < n_ep; ++e) {
    if (e % 16 == 0) {
      CRIRL_RETURN_IF_ERROR(ReportProgress(
          progress, {"hessian", static_cast<double>(e) / n_ep,
                     absl::StrCat("episode ", e, " of ", n_ep)}));
    }
    ep_states.clear();
    int32_t q = 0;
    const auto g = g_.col(e);
    double trace_b = 0.0, gbg = 0.0, bb = 0.0;
    int64_t support_cost = 0;
    SparseMatrix::InnerIterator it(counts_, e);
    while (it) {
      const int32_t v = pair_vstate_[it.row()];
      ms.setZero();
      for (; it && pair_vstate_[it.row()] == v; ++it)
        ms += it.value() * scores_->action_hessian[it.row()];
      const int32_t f0 = feature_begin_[v], f1 = feature_begin_[v + 1];
      double zz = 0.0;
      u.setZero();
      for (int32_t p = f0; p < f1; ++p) {
        const double z = feature_value_[p];
        zz += z * z;
        for (int32_t b = 0; b < na; ++b) u(b) += g(b * nfa + feature_index_[p]) * z;
      }
      // tr kron(m, zz^T) = tr(m) ||z||^2; g^T kron(m, zz^T) g = u^T m u with
      // u = G_e^T z (G_e the nfa x |A| reshape of g_e).
      trace_b += ms.trace() * zz;
      gbg += u.dot(ms * u);
      if (disjoint) {
        bb += zz * zz * ms.squaredNorm();
        continue;
      }
      if (q >= ep_m.cols()) ep_m.conservativeResize(nsym, std::max<Eigen::Index>(16, 2 * q));
      for (int32_t b = 0, t = 0; b < na; ++b)
        for (int32_t d = b; d < na; ++d, ++t) ep_m(t, q) = b == d ? ms(b, d) : sqrt2 * ms(b, d);
      ep_states.push_back(v);
      support_cost += static_cast<int64_t>(f1 - f0) * (f1 - f0);
      ++q;
    }
    if (!disjoint && q > 0) {
      if (use_accumulator && support_cost <= static_cast<int64_t>(q) * q) {
        for (int32_t a = 0; a < q; ++a) {
          const int32_t v = ep_states[a];
          const auto mv = ep_m.col(a);
          for (int32_t p = feature_begin_[v]; p < feature_begin_[v + 1]; ++p) {
            for (int32_t r = feature_begin_[v]; r < feature_begin_[v + 1]; ++r) {
              const int32_t cell = feature_index_[p] * nfa + feature_index_[r];
              if (!touched_mark[cell]) {
                touched_mark[cell] = 1;
                touched.push_back(cell);
              }
              const double zz = feature_value_[p] * feature_value_[r];
              double* dst = &acc[static_cast<size_t>(cell) * nsym];
              for (int32_t t = 0; t < nsym; ++t) dst[t] += zz * mv(t);
            }
          }
        }
        for (int32_t cell : touched) {
          double* dst = &acc[static_cast<size_t>(cell) * nsym];
          for (int32_t t = 0; t < nsym; ++t) {
            bb += dst[t] * dst[t];
            dst[t] = 0.0;
          }
          touched_mark[cell] = 0;
        }
        touched.clear();
      } else {
        const auto mq = ep_m.leftCols(q);
        const Matrix mm = mq.transpose() * mq;  // <m_s, m_s'>_F
        for (int32_t a = 0; a < q; ++a) {
          for (int32_t c = 0; c <= a; ++c) {
            const int32_t va = ep_states[a], vc = ep_states[c];
            // z_a^T z_c over the sorted supports.
            double kac = 0.0;
            int32_t p = feature_begin_[va], r = feature_begin_[vc];
            while (p < feature_begin_[va + 1] && r < feature_begin_[vc + 1]) {
              if (feature_index_[p] < feature_index_[r]) {
                ++p;
              } else if (feature_index_[p] > feature_index_[r]) {
                ++r;
              } else {
                kac += feature_value_[p++] * feature_value_[r++];
              }
            }
            bb += (a == c ? 1.0 : 2.0) * kac * kac * mm(a, c);
          }
        }
      }
    }
    const double gg = g.squaredNorm();
    trace_m_(e) = gg + trace_b;
    // ||g g^T + B||^2 = ||g||^4 + 2 g^T B g + ||B||^2.
    w_(e) = gg * gg + 2.0 * gbg + bb;
  }
  return absl::OkStatus();
}

Matrix HessianEstimator::StructuredCombine(ConstVectorRef coeffs) const {
  const int32_t na = num_actions_;
  const int32_t nfa = num_active_features_;
  // G diag(c) G^T = G_+ G_+^T - G_- G_-^T with G_+- the columns sqrt(|c_e|)
  // g_e of positive / negative c_e: two symmetric rank updates (half the
  // flops of the general product).
  Eigen::Index num_pos = 0, num_neg = 0;
  for (Eigen::Index e = 0; e < coeffs.size(); ++e) {
    if (coeffs(e) > 0.0) ++num_pos;
    if (coeffs(e) < 0.0) ++num_neg;
  }
  Matrix pos(k_, num_pos), neg(k_, num_neg);
  for (Eigen::Index e = 0, ip = 0, in = 0; e < coeffs.size(); ++e) {
    if (coeffs(e) > 0.0) pos.col(ip++) = std::sqrt(coeffs(e)) * g_.col(e);
    if (coeffs(e) < 0.0) neg.col(in++) = std::sqrt(-coeffs(e)) * g_.col(e);
  }
  Matrix out = Matrix::Zero(k_, k_);
  if (num_pos > 0) out.selfadjointView<Eigen::Lower>().rankUpdate(pos, 1.0);
  if (num_neg > 0) out.selfadjointView<Eigen::Lower>().rankUpdate(neg, -1.0);
  for (int32_t c = 1; c < k_; ++c)
    for (int32_t r = 0; r < c; ++r) out(r, c) = out(c, r);
  const Vector per_pair = counts_ * coeffs;
  const int32_t num_vstates = static_cast<int32_t>(state_begin_.size()) - 1;
  Matrix ms(na, na);
  for (int32_t v = 0; v < num_vstates; ++v) {
    ms.setZero();
    bool any = false;
    for (int32_t j = state_begin_[v]; j < state_begin_[v + 1]; ++j) {
      if (per_pair(j) == 0.0) continue;
      ms += per_pair(j) * scores_->action_hessian[j];
      any = true;
    }
    if (!any) continue;
    const int32_t f0 = feature_begin_[v], f1 = feature_begin_[v + 1];
    for (int32_t d = 0; d < na; ++d) {
      for (int32_t b = 0; b < na; ++b) {
        const double mbd = ms(b, d);
        if (mbd == 0.0) continue;
        for (int32_t r = f0; r < f1; ++r) {
          const double zr = mbd * feature_value_[r];
          double* col = out.col(d * nfa + feature_index_[r]).data() + b * nfa;
          for (int32_t p = f0; p < f1; ++p) col[feature_index_[p]] += zr * feature_value_[p];
        }
      }
    }
  }
  return out;
}

absl::StatusOr<HessianEstimator> HessianEstimator::FromEpisodeTerms(
    Matrix episode_scores, const std::vector<Matrix>& episode_matrices,
    const SparseMatrix& discounted_visits) {
  const Eigen::Index k = episode_scores.rows();
  const Eigen::Index n_ep = episode_scores.cols();
  if (n_ep == 0) return absl::InvalidArgumentError("episodes: no episodes");
  if (static_cast<Eigen::Index>(episode_matrices.size()) != n_ep ||
      discounted_visits.cols() != n_ep) {
    return absl::InvalidArgumentError(absl::StrCat(
        "hessian: ", n_ep, " score columns, ", episode_matrices.size(), " matrices and ",
        discounted_visits.cols(), " visit columns must agree"));
  }
  HessianEstimator est;
  est.k_ = static_cast<int32_t>(k);
  est.g_ = std::move(episode_scores);
  est.trace_m_.resize(n_ep);
  est.w_.resize(n_ep);
  est.m_all_.resize(k * k, n_ep);
  for (Eigen::Index e = 0; e < n_ep; ++e) {
    const Matrix& m = episode_matrices[e];
    if (m.rows() != k || m.cols() != k) {
      return absl::InvalidArgumentError(
          absl::StrCat("hessian: episode ", e, " matrix is ", m.rows(), " x ", m.cols(),
                       ", expected ", k, " x ", k));
    }
    est.trace_m_(e) = m.trace();
    est.w_(e) = m.squaredNorm();
    est.m_all_.col(e) = Eigen::Map<const Vector>(m.data(), m.size());
  }
  est.gamma_ = discounted_visits;
  est.FinishBaseline();
  return est;
}

void HessianEstimator::FinishBaseline() {
  // h = (Gamma - m 1^T) / N, m = Gamma w / sum w.
  const Eigen::Index n_ep = gamma_.cols();
  const double wsum = w_.sum();
  mean_visits_ = wsum > 0.0 ? Vector(gamma_ * w_ / wsum)
                            : Vector(gamma_ * Vector::Constant(n_ep, 1.0 / n_ep));
  t_ = HTimes(trace_m_);
  gradient_baseline_weights_ = g_.colwise().squaredNorm().transpose();
}

Matrix HessianEstimator::HTransposeTimes(ConstMatrixRef psi) const {
  Matrix out = gamma_.transpose() * psi;
  out.rowwise() -= mean_visits_.transpose() * psi;
  return out / static_cast<double>(num_episodes());
}

absl::StatusOr<Matrix> HessianEstimator::HTransposeTimes(
    ConstMatrixRef psi, Eigen::Index block_cols,
    const std::function<absl::Status()>& poll) const {
  Matrix out(num_episodes(), psi.cols());
  for (Eigen::Index c = 0; c < psi.cols(); c += block_cols) {
    CRIRL_RETURN_IF_ERROR(poll());
    const Eigen::Index w = std::min(block_cols, psi.cols() - c);
    out.middleCols(c, w) = HTransposeTimes(psi.middleCols(c, w));
  }
  return out;
}

Matrix HessianEstimator::HTimes(ConstMatrixRef c) const {
  Matrix out = gamma_ * c;
  out -= mean_visits_ * c.colwise().sum();
  return out / static_cast<double>(num_episodes());
}

Matrix HessianEstimator::EpisodeMatrix(int32_t e) const {
  if (cached()) return Eigen::Map<const Matrix>(m_all_.col(e).data(), k_, k_);
  return BuildEpisodeMatrix(e);
}

Matrix HessianEstimator::BuildEpisodeMatrix(int32_t e) const {
  const ScoreMatrix& sc = *scores_;
  const int32_t na = num_actions_;
  const int32_t nfa = num_active_features_;
  // Group the Hessian terms by state: sum_j cnt kron(m_j, z z^T).
  std::map<int32_t, Matrix> per_state;
  for (SparseMatrix::InnerIterator it(counts_, e); it; ++it) {
    const int32_t j = static_cast<int32_t>(it.row());
    auto [pos, inserted] = per_state.try_emplace(pair_vstate_[j], Matrix::Zero(na, na));
    pos->second += it.value() * sc.action_hessian[j];
  }
  Matrix m = g_.col(e) * g_.col(e).transpose();
  Vector z(nfa);
  for (const auto& [v, ms] : per_state) {
    z.setZero();
    for (int32_t p = feature_begin_[v]; p < feature_begin_[v + 1]; ++p)
      z(feature_index_[p]) = feature_value_[p];
    const Matrix zz = z * z.transpose();
    for (int32_t b = 0; b < na; ++b)
      for (int32_t d = 0; d < na; ++d)
        if (ms(b, d) != 0.0) m.block(b * nfa, d * nfa, nfa, nfa) += ms(b, d) * zz;
  }
  return m;
}

Matrix HessianEstimator::Combine(ConstVectorRef coeffs) const {
  if (cached()) {
    const Vector flat = m_all_ * coeffs;
    return Eigen::Map<const Matrix>(flat.data(), k_, k_);
  }
  if (structured_) return StructuredCombine(coeffs);
  Matrix out = Matrix::Zero(k_, k_);
  for (int32_t e = 0; e < num_episodes(); ++e)
    if (coeffs(e) != 0.0) out += coeffs(e) * EpisodeMatrix(e);
  return out;
}

bool HessianEstimator::ForEachHessian(
    ConstMatrixRef psi, const std::function<bool(int32_t, const Matrix&)>& visit) const {
  const Matrix coeffs = HTransposeTimes(psi);  // N x p
  const Eigen::Index p = psi.cols();
  if (!cached()) {
    for (Eigen::Index i = 0; i < p; ++i)
      if (!visit(static_cast<int32_t>(i), Combine(coeffs.col(i)))) return false;
    return true;
  }
  constexpr Eigen::Index kBatch = 16;
  for (Eigen::Index i0 = 0; i0 < p; i0 += kBatch) {
    const Eigen::Index nb = std::min(kBatch, p - i0);
    const Matrix flat = m_all_ * coeffs.middleCols(i0, nb);  // k^2 x nb
    for (Eigen::Index b = 0; b < nb; ++b) {
      const Matrix hb = Eigen::Map<const Matrix>(flat.col(b).data(), k_, k_);
      if (!visit(static_cast<int32_t>(i0 + b), hb)) return false;
    }
  }
  return true;
}

HessianEstimator::Products HessianEstimator::MakeProducts(ConstMatrixRef coeffs) const {
  Products out(this);
  out.coeffs_ = coeffs;
  const Eigen::Index b = coeffs.cols();
  if (!structured_) {
    out.formed_.reserve(b);
    if (cached()) {
      const Matrix flat = m_all_ * coeffs;  // k^2 x b
      for (Eigen::Index i = 0; i < b; ++i)
        out.formed_.push_back(Eigen::Map<const Matrix>(flat.col(i).data(), k_, k_));
    } else {
      for (Eigen::Index i = 0; i < b; ++i) out.formed_.push_back(Combine(coeffs.col(i)));
    }
    return out;
  }
  const int32_t na = num_actions_;
  const int32_t num_pairs = static_cast<int32_t>(counts_.rows());
  const int32_t num_vstates = static_cast<int32_t>(state_begin_.size()) - 1;
  out.action_scores_.resize(na, num_pairs);
  for (int32_t j = 0; j < num_pairs; ++j) out.action_scores_.col(j) = scores_->action_score[j];
  // m_s(c) = sum_{j in s} (C c)_j m_j, as in StructuredCombine.
  const Matrix per_pair = counts_ * coeffs;  // |D| x b
  out.state_hessians_.assign(b, Matrix::Zero(static_cast<Eigen::Index>(na) * na, num_vstates));
  for (Eigen::Index i = 0; i < b; ++i) {
    for (int32_t v = 0; v < num_vstates; ++v) {
      Eigen::Map<Matrix> ms(out.state_hessians_[i].col(v).data(), na, na);
      for (int32_t j = state_begin_[v]; j < state_begin_[v + 1]; ++j)
        if (per_pair(j, i) != 0.0) ms += per_pair(j, i) * scores_->action_hessian[j];
    }
  }
  out.pair_values_.resize(num_pairs);
  out.episode_values_.resize(counts_.cols());
  out.state_values_.resize(na, num_vstates);
  out.work_.resize(na);
  return out;
}

void HessianEstimator::Products::Apply(int32_t i, ConstVectorRef v, Eigen::Ref<Vector> out) {
  if (!formed_.empty()) {
    out.noalias() = formed_[i] * v;
    return;
  }
  const HessianEstimator& e = *est_;
  const int32_t na = e.num_actions_;
  const int32_t nfa = e.num_active_features_;
  const int32_t num_vstates = static_cast<int32_t>(e.state_begin_.size()) - 1;
  const double* vd = v.data();
  // u_s = G_s^T v with G_s the nfa x |A| reshape restricted to z_s: the
  // score of pair j of s is kron(c_j, z_s), so (S v)_j = c_j^T u_s, and the
  // log-policy Hessian term of s acts on v through u_s as well.
  for (int32_t s = 0; s < num_vstates; ++s) {
    double* u = state_values_.col(s).data();
    for (int32_t a = 0; a < na; ++a) u[a] = 0.0;
    for (int32_t p = e.feature_begin_[s]; p < e.feature_begin_[s + 1]; ++p) {
      const double z = e.feature_value_[p];
      const double* vf = vd + e.feature_index_[p];
      for (int32_t a = 0; a < na; ++a) u[a] += vf[a * nfa] * z;
    }
    for (int32_t j = e.state_begin_[s]; j < e.state_begin_[s + 1]; ++j) {
      const double* c = action_scores_.col(j).data();
      double sv = 0.0;
      for (int32_t a = 0; a < na; ++a) sv += c[a] * u[a];
      pair_values_(j) = sv;
    }
  }
  // G diag(coeffs_i) G^T v = S^T C diag(coeffs_i) C^T S v.
  episode_values_.noalias() = e.counts_.transpose() * pair_values_;
  episode_values_.array() *= coeffs_.col(i).array();
  pair_values_.noalias() = e.counts_ * episode_values_;
  out.setZero();
  double* od = out.data();
  double* w = work_.data();
  const double* hs = state_hessians_[i].data();
  const double* cs = action_scores_.data();
  const double* pv = pair_values_.data();
  for (int32_t s = 0; s < num_vstates; ++s) {
    // w = m_s u_s + sum_{j in s} (C diag(coeffs_i) C^T S v)_j c_j (|A|).
    const double* u = state_values_.col(s).data();
    const double* ms = hs + static_cast<size_t>(s) * na * na;
    for (int32_t b = 0; b < na; ++b) w[b] = 0.0;
    for (int32_t d = 0; d < na; ++d) {
      const double ud = u[d];
      const double* col = ms + d * na;
      for (int32_t b = 0; b < na; ++b) w[b] += col[b] * ud;
    }
    for (int32_t j = e.state_begin_[s]; j < e.state_begin_[s + 1]; ++j) {
      const double x = pv[j];
      const double* c = cs + static_cast<size_t>(j) * na;
      for (int32_t b = 0; b < na; ++b) w[b] += x * c[b];
    }
    for (int32_t p = e.feature_begin_[s]; p < e.feature_begin_[s + 1]; ++p) {
      const double z = e.feature_value_[p];
      double* of = od + e.feature_index_[p];
      for (int32_t a = 0; a < na; ++a) of[a * nfa] += w[a] * z;
    }
  }
}

Vector HessianEstimator::Gradient(ConstVectorRef psi) const {
  const Vector returns = gamma_.transpose() * psi;
  const double wsum = gradient_baseline_weights_.sum();
  const double b = wsum > 0.0 ? gradient_baseline_weights_.dot(returns) / wsum : returns.mean();
  return g_ * (returns.array() - b).matrix() / static_cast<double>(num_episodes());
}

}  // namespace crirl
