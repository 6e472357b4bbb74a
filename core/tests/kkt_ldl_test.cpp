#include "wingswarm/core/kkt_ldl.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

namespace wingswarm::core::kkt_ldl {
namespace {

// A symmetric matrix as Ipopt hands it to MA27: 1-based triplets of either triangle, duplicates
// summed.
struct Triplets {
  int n = 0;
  std::vector<int> irn, icn;
  std::vector<double> val;
  void add(int i, int j, double v) {
    irn.push_back(i + 1);
    icn.push_back(j + 1);
    val.push_back(v);
  }
  Eigen::MatrixXd dense() const {
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t e = 0; e < val.size(); ++e) {
      const int i = irn[e] - 1;
      const int j = icn[e] - 1;
      m(i, j) += val[e];
      if (i != j) m(j, i) += val[e];
    }
    return m;
  }
};

// The calling sequence of Ipopt's Ma27TSolverInterface, workspace growth included.
class Ma27Session {
 public:
  explicit Ma27Session(const Triplets& t, double pivtol = 0.01, double la_factor = 5.0)
      : t_(t) {
    initialize(icntl_, cntl_);
    cntl_[0] = pivtol;
    n_ = t.n;
    nz_ = static_cast<int>(t.val.size());
    ikeep_.resize(3 * static_cast<std::size_t>(n_));
    std::vector<int> iw(static_cast<std::size_t>(2 * nz_ + 3 * n_ + 1) * 2);
    std::vector<int> iw1(2 * static_cast<std::size_t>(n_));
    int liw = static_cast<int>(iw.size());
    int iflag = 0;
    double ops = 0.0;
    analyse(&n_, &nz_, t.irn.data(), t.icn.data(), iw.data(), &liw, ikeep_.data(), iw1.data(),
            &nsteps_, &iflag, icntl_, cntl_, info_, &ops);
    analyse_flag_ = info_[0];
    la_ = std::max(nz_, static_cast<int>(la_factor * info_[4]));
    liw_ = static_cast<int>(5.0 * info_[5]);
  }
  int analyse_flag() const { return analyse_flag_; }
  int steps() const { return nsteps_; }

  // Factorizes (growing the workspace as Ipopt does); returns INFO(1).
  int factorize_values(const std::vector<double>& values) {
    for (int attempt = 0; attempt < 4; ++attempt) {
      a_.assign(static_cast<std::size_t>(la_), 0.0);
      iw_.assign(static_cast<std::size_t>(liw_), 0);
      std::copy(values.begin(), values.end(), a_.begin());
      std::vector<int> iw1(2 * static_cast<std::size_t>(n_));
      factorize(&n_, &nz_, t_.irn.data(), t_.icn.data(), a_.data(), &la_, iw_.data(), &liw_,
                ikeep_.data(), &nsteps_, &maxfrt_, iw1.data(), icntl_, cntl_, info_);
      if (info_[0] == -4) {
        ++growths_;
        la_ = 2 * info_[1];
        continue;
      }
      if (info_[0] == -3) {
        ++growths_;
        liw_ = 2 * info_[1];
        continue;
      }
      return info_[0];
    }
    return info_[0];
  }
  int factorize_values() { return factorize_values(t_.val); }
  int negative() const { return info_[14]; }
  int info(int i) const { return info_[i]; }
  int growths() const { return growths_; }
  void shrink_workspace(int la) { la_ = la; }

  Eigen::VectorXd solve_rhs(const Eigen::VectorXd& b) {
    Eigen::VectorXd x = b;
    std::vector<double> w(static_cast<std::size_t>(maxfrt_));
    std::vector<int> iw1(static_cast<std::size_t>(std::max(nsteps_, 1)));
    solve(&n_, a_.data(), &la_, iw_.data(), &liw_, w.data(), &maxfrt_, x.data(), iw1.data(),
          &nsteps_, icntl_, cntl_);
    return x;
  }

 private:
  const Triplets& t_;
  int n_ = 0, nz_ = 0, nsteps_ = 0, maxfrt_ = 0, la_ = 0, liw_ = 0, growths_ = 0;
  int analyse_flag_ = 0;
  int icntl_[30] = {};
  double cntl_[5] = {};
  int info_[20] = {};
  std::vector<int> ikeep_, iw_;
  std::vector<double> a_;
};

// A KKT matrix of the shape of our transcription: `stages` knots of nx + nu primal variables with
// an indefinite Hessian block per pair of neighbouring knots, nx defect rows per interval, one
// free time step coupled to every defect and every knot (the border), and `extra` inequality rows
// of a knot's first three states with their slacks; Ipopt's diagonal Sigma on the primal
// variables and slacks, -delta_c on the constraints. The variables are shuffled.
Triplets transcription_kkt(int stages, int nx, int nu, int extra, double delta_c, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> pos(0.01, 10.0);
  const int nz_knot = nx + nu;
  const int n_primal = stages * nz_knot + 1;
  const int h = stages * nz_knot;
  const int n_slack = extra;
  const int n_defect = (stages - 1) * nx;
  const int n = n_primal + n_slack + n_defect + extra;
  std::vector<int> shuffle(static_cast<std::size_t>(n));
  std::iota(shuffle.begin(), shuffle.end(), 0);
  std::shuffle(shuffle.begin(), shuffle.end(), rng);
  Triplets t;
  t.n = n;
  std::bernoulli_distribution coin(0.5);
  auto add = [&](int i, int j, double v) {
    const int a = shuffle[i];
    const int b = shuffle[j];
    if (coin(rng)) {
      t.add(a, b, v);
    } else if (coin(rng)) {
      t.add(b, a, v);
    } else {  // split into two duplicates
      t.add(a, b, 0.5 * v);
      t.add(b, a, 0.5 * v);
    }
  };
  // Hessian: dense blocks over knots k and k + 1 (lower triangle of the pair), indefinite.
  for (int k = 0; k < stages; ++k) {
    for (int i = 0; i < nz_knot; ++i) {
      const int gi = k * nz_knot + i;
      add(gi, gi, u(rng) + pos(rng) * 0.1);
      for (int j = 0; j < i; ++j) add(gi, k * nz_knot + j, 0.3 * u(rng));
      if (k + 1 < stages) {
        for (int j = 0; j < nz_knot; ++j) add((k + 1) * nz_knot + j, gi, 0.2 * u(rng));
      }
      add(h, gi, 0.1 * u(rng));
    }
  }
  add(h, h, 1.0 + pos(rng));
  // Defects: x_{k+1} - x_k - (dense terms in x_k, u_k, x_{k+1}, u_{k+1}, h).
  for (int k = 0; k + 1 < stages; ++k) {
    for (int r = 0; r < nx; ++r) {
      const int row = n_primal + n_slack + k * nx + r;
      for (int j = 0; j < nz_knot; ++j) {
        double v = 0.1 * u(rng);
        if (j == r) v -= 1.0;
        add(row, k * nz_knot + j, v);
        double w = 0.1 * u(rng);
        if (j == r) w += 1.0;
        add(row, (k + 1) * nz_knot + j, w);
      }
      add(row, h, u(rng));
      if (delta_c != 0.0) add(row, row, -delta_c);
    }
  }
  // Inequalities d(x) - s = 0 on knots' first three states.
  for (int e = 0; e < extra; ++e) {
    const int knot = 1 + e % (stages - 1);
    const int slack = n_primal + e;
    const int row = n_primal + n_slack + n_defect + e;
    for (int a = 0; a < 3; ++a) add(row, knot * nz_knot + a, u(rng));
    add(row, h, 0.5 * u(rng));
    add(row, slack, -1.0);
    add(slack, slack, pos(rng));
    if (delta_c != 0.0) add(row, row, -delta_c);
  }
  return t;
}

struct Inertia {
  int positive = 0, negative = 0, zero = 0;
};

Inertia inertia(const Eigen::MatrixXd& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m);
  Inertia in;
  const double tol = 1e-10 * es.eigenvalues().cwiseAbs().maxCoeff();
  for (int i = 0; i < m.rows(); ++i) {
    const double v = es.eigenvalues()(i);
    if (v > tol) {
      ++in.positive;
    } else if (v < -tol) {
      ++in.negative;
    } else {
      ++in.zero;
    }
  }
  return in;
}

Eigen::VectorXd random_vector(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v(i) = g(rng);
  return v;
}

double relative_residual(const Eigen::MatrixXd& m, const Eigen::VectorXd& x, const Eigen::VectorXd& b) {
  return (m * x - b).norm() / (m.norm() * x.norm() + b.norm());
}

TEST(KktLdl, SolvesTranscriptionKktsAndCountsTheirNegativeEigenvalues) {
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const Triplets t = transcription_kkt(11, 16, 4, 12, 0.0, seed);
    Ma27Session s(t);
    ASSERT_EQ(s.analyse_flag(), 0);
    EXPECT_GT(s.steps(), 4) << "the chain of knots should give many levels";
    ASSERT_EQ(s.factorize_values(), 0) << "seed " << seed;
    const Eigen::MatrixXd m = t.dense();
    const Inertia in = inertia(m);
    ASSERT_EQ(in.zero, 0);
    EXPECT_EQ(s.negative(), in.negative) << "seed " << seed;
    const Eigen::VectorXd b = random_vector(t.n, seed);
    const Eigen::VectorXd x = s.solve_rhs(b);
    EXPECT_LT(relative_residual(m, x, b), 1e-12) << "seed " << seed;
    const Eigen::VectorXd x_ref = m.fullPivLu().solve(b);
    EXPECT_LT((x - x_ref).norm(), 1e-8 * x_ref.norm()) << "seed " << seed;
  }
}

TEST(KktLdl, NeedsTwoByTwoPivotsWhereTheDiagonalIsZero) {
  // [0 J'; J 0] with J square and a zero diagonal: no 1x1 pivot exists; the inertia is (n, n).
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const int k = 30;
    Triplets t;
    t.n = 2 * k;
    for (int i = 0; i < k; ++i) {
      t.add(k + i, i, 2.0 + u(rng));
      if (i + 1 < k) t.add(k + i, i + 1, u(rng));
    }
    Ma27Session s(t);
    ASSERT_EQ(s.factorize_values(), 0);
    EXPECT_EQ(s.negative(), k);
    const Eigen::MatrixXd m = t.dense();
    const Eigen::VectorXd b = random_vector(t.n, seed + 100);
    EXPECT_LT(relative_residual(m, s.solve_rhs(b), b), 1e-13);
  }
}

TEST(KktLdl, ReportsAnIndefiniteHessianThroughTheInertia) {
  // Ipopt's inertia correction raises delta_w until the count of negative eigenvalues equals the
  // number of constraints; the count must follow the matrix through such a change.
  const Triplets t0 = transcription_kkt(6, 4, 2, 3, 0.0, 7);
  Triplets t = t0;
  const Eigen::MatrixXd m0 = t0.dense();
  Ma27Session s(t);
  ASSERT_EQ(s.factorize_values(), 0);
  EXPECT_EQ(s.negative(), inertia(m0).negative);
  // Shift the whole diagonal down: more negative eigenvalues.
  for (int i = 0; i < t.n; ++i) t.add(i, i, -3.0);
  Ma27Session s2(t);
  ASSERT_EQ(s2.factorize_values(), 0);
  EXPECT_EQ(s2.negative(), inertia(t.dense()).negative);
  EXPECT_GT(s2.negative(), s.negative());
}

TEST(KktLdl, FlagsASingularMatrix) {
  // Two equal defect rows: the Jacobian loses rank and the KKT matrix is singular.
  Triplets t;
  t.n = 4;
  t.add(0, 0, 1.0);
  t.add(1, 1, 1.0);
  t.add(2, 0, 1.0);
  t.add(2, 1, 1.0);
  t.add(3, 0, 1.0);
  t.add(3, 1, 1.0);
  Ma27Session s(t);
  EXPECT_EQ(s.factorize_values(), 3);
  EXPECT_EQ(s.info(1), 3);  // the rank
  // With -delta_c on the constraint block (Ipopt's remedy) it is regular again.
  t.add(2, 2, -1e-8);
  t.add(3, 3, -1e-8);
  Ma27Session s2(t);
  EXPECT_EQ(s2.factorize_values(), 0);
  EXPECT_EQ(s2.negative(), 2);
}

TEST(KktLdl, DelaysPivotsThatFailTheThresholdIntoLaterFronts) {
  // A chain with a zero diagonal: no 1x1 pivot passes anywhere, so every variable is delayed
  // from front to front into the last one, where Bunch and Kaufman's 2x2 pivots take them. The
  // eigenvalues are 2 cos(k pi / (n + 1)): half negative, none zero for even n.
  Triplets t;
  t.n = 40;
  for (int i = 0; i + 1 < t.n; ++i) t.add(i + 1, i, 1.0 + 0.01 * i);
  Ma27Session s(t);
  ASSERT_GE(s.steps(), 4);
  ASSERT_EQ(s.factorize_values(), 0);
  EXPECT_EQ(s.negative(), t.n / 2);
  const Eigen::VectorXd b = random_vector(t.n, 4);
  EXPECT_LT(relative_residual(t.dense(), s.solve_rhs(b), b), 1e-13);
  // With a few nonzero diagonal entries, some pivots are taken early and the rest delayed.
  for (int i = 0; i < t.n; i += 7) t.add(i, i, 0.5);
  Ma27Session s2(t);
  ASSERT_EQ(s2.factorize_values(), 0);
  EXPECT_EQ(s2.negative(), inertia(t.dense()).negative);
  EXPECT_LT(relative_residual(t.dense(), s2.solve_rhs(b), b), 1e-13);
}

TEST(KktLdl, FlagsAVariableWithoutEntriesInTheMiddleOfTheChain) {
  // A transcription whose one state has a zero row and column (a variable that nothing
  // constrains or costs): singular, found when the delayed variable reaches the last front.
  Triplets t = transcription_kkt(8, 4, 2, 2, 0.0, 13);
  // Zero every entry of one variable (chosen after the shuffle: the row of the first entry).
  const int v = t.irn[0] - 1;
  for (std::size_t e = 0; e < t.val.size(); ++e) {
    if (t.irn[e] - 1 == v || t.icn[e] - 1 == v) t.val[e] = 0.0;
  }
  Ma27Session s(t);
  EXPECT_EQ(s.factorize_values(), 3);
  EXPECT_EQ(s.info(1), t.n - 1);  // the rank
}

TEST(KktLdl, AsksForMoreWorkspaceAndThenSucceeds) {
  const Triplets t = transcription_kkt(8, 6, 2, 4, 0.0, 3);
  Ma27Session s(t, 0.01, 1.0);
  s.shrink_workspace(static_cast<int>(t.val.size()));
  ASSERT_EQ(s.factorize_values(), 0);
  EXPECT_GE(s.growths(), 1);
  const Eigen::VectorXd b = random_vector(t.n, 9);
  EXPECT_LT(relative_residual(t.dense(), s.solve_rhs(b), b), 1e-12);
}

TEST(KktLdl, IgnoresAndCountsIndicesOutOfRange) {
  Triplets t = transcription_kkt(4, 3, 1, 2, 0.0, 5);
  const Eigen::MatrixXd m = t.dense();
  t.add(t.n + 4, 0, 1.0);  // row beyond N
  t.irn.push_back(0);      // row 0 (1-based indices)
  t.icn.push_back(1);
  t.val.push_back(2.0);
  Ma27Session s(t);
  EXPECT_EQ(s.analyse_flag(), 1);
  EXPECT_EQ(s.factorize_values(), 1);
  EXPECT_EQ(s.info(1), 2);
  const Eigen::VectorXd b = random_vector(t.n, 2);
  EXPECT_LT(relative_residual(m, s.solve_rhs(b), b), 1e-12);
}

TEST(KktLdl, RefusesValuesOnAnotherStructure) {
  // A chain (tridiagonal) has one variable per level; an entry between its two ends does not fit
  // the analysed blocks.
  Triplets t;
  t.n = 40;
  for (int i = 0; i < t.n; ++i) {
    t.add(i, i, 4.0);
    if (i + 1 < t.n) t.add(i + 1, i, 1.0);
  }
  Triplets other = t;
  other.add(t.n - 1, 0, 1.0);
  int n = t.n;
  int nz = static_cast<int>(other.val.size());
  int nz_analysed = static_cast<int>(t.val.size());
  std::vector<int> ikeep(3 * static_cast<std::size_t>(n));
  std::vector<int> iw(4 * static_cast<std::size_t>(nz + n)), iw1(2 * static_cast<std::size_t>(n));
  int liw = static_cast<int>(iw.size()), iflag = 0, nsteps = 0, icntl[30], info[20];
  double cntl[5], ops = 0.0;
  initialize(icntl, cntl);
  analyse(&n, &nz_analysed, t.irn.data(), t.icn.data(), iw.data(), &liw, ikeep.data(), iw1.data(),
          &nsteps, &iflag, icntl, cntl, info, &ops);
  ASSERT_EQ(info[0], 0);
  EXPECT_GE(nsteps, 4);
  std::vector<double> a(static_cast<std::size_t>(std::max(nz, 5 * info[4])));
  std::copy(other.val.begin(), other.val.end(), a.begin());
  int la = static_cast<int>(a.size());
  std::vector<int> fiw(static_cast<std::size_t>(5 * info[5]));
  int lfiw = static_cast<int>(fiw.size());
  int maxfrt = 0;
  factorize(&n, &nz, other.irn.data(), other.icn.data(), a.data(), &la, fiw.data(), &lfiw,
            ikeep.data(), &nsteps, &maxfrt, iw1.data(), icntl, cntl, info);
  EXPECT_EQ(info[0], -6);
  EXPECT_EQ(info[1], nz);  // the entry that does not fit
}

TEST(KktLdl, FactorizesStructuresInTurnAndOneThatReusesAnothersMemory) {
  // The factorization keeps, per thread, where each entry is assembled for the last structure it
  // saw. Two structures in turn must each be factorized as their own, and so must a structure
  // written over another's arrays (the same addresses, the same sizes, other indices).
  Triplets ta = transcription_kkt(11, 16, 4, 12, 0.0, 21);
  Triplets tb = transcription_kkt(11, 16, 4, 12, 0.0, 22);  // another sparsity pattern
  // Of the same size: zero duplicates of diagonal entries (duplicates are summed) on the smaller.
  Triplets& smaller = tb.val.size() < ta.val.size() ? tb : ta;
  const std::size_t target = std::max(ta.val.size(), tb.val.size());
  for (int i = 0; smaller.val.size() < target; i = (i + 1) % smaller.n) smaller.add(i, i, 0.0);
  ASSERT_NE(ta.irn, tb.irn);
  Ma27Session sa(ta);
  Ma27Session sb(tb);
  const Eigen::VectorXd b = random_vector(ta.n, 3);
  for (int round = 0; round < 3; ++round) {
    ASSERT_EQ(sa.factorize_values(), 0);
    EXPECT_LT(relative_residual(ta.dense(), sa.solve_rhs(b), b), 1e-12) << "round " << round;
    ASSERT_EQ(sb.factorize_values(), 0);
    EXPECT_LT(relative_residual(tb.dense(), sb.solve_rhs(b), b), 1e-12) << "round " << round;
  }
  Triplets t = ta;
  const int* irn_before = t.irn.data();
  {
    Ma27Session s(t);
    ASSERT_EQ(s.factorize_values(), 0);
    EXPECT_LT(relative_residual(ta.dense(), s.solve_rhs(b), b), 1e-12);
  }
  t.irn = tb.irn;  // in place: same capacity, same memory
  t.icn = tb.icn;
  t.val = tb.val;
  ASSERT_EQ(t.irn.data(), irn_before);
  Ma27Session s(t);
  ASSERT_EQ(s.factorize_values(), 0);
  EXPECT_LT(relative_residual(tb.dense(), s.solve_rhs(b), b), 1e-12);
}

TEST(KktLdl, FactorizesConcurrentlyFromSeveralThreads) {
  std::vector<Triplets> mats;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) mats.push_back(transcription_kkt(11, 16, 4, 10, 0.0, seed));
  std::vector<Eigen::VectorXd> serial, parallel(mats.size());
  for (const Triplets& t : mats) {
    Ma27Session s(t);
    EXPECT_EQ(s.factorize_values(), 0);
    serial.push_back(s.solve_rhs(random_vector(t.n, 1)));
  }
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < mats.size(); ++i) {
    threads.emplace_back([&, i] {
      for (int rep = 0; rep < 5; ++rep) {
        Ma27Session s(mats[i]);
        s.factorize_values();
        parallel[i] = s.solve_rhs(random_vector(mats[i].n, 1));
      }
    });
  }
  for (std::thread& th : threads) th.join();
  for (std::size_t i = 0; i < mats.size(); ++i) EXPECT_EQ(serial[i], parallel[i]);
}

}  // namespace
}  // namespace wingswarm::core::kkt_ldl
