#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

struct Front : Observer {
  std::vector<double> t, x;
  void onSample(const ProbeSample& s) override {
    t.push_back(s.time);
    x.push_back(s.front);
  }
  double at(double time) const {
    for (std::size_t k = 1; k < t.size(); ++k)
      if (t[k] >= time) return x[k - 1] + (x[k] - x[k - 1]) * (time - t[k - 1]) / (t[k] - t[k - 1]);
    return x.back();
  }
};

std::vector<std::pair<double, double>> martinMoyce() {
  std::ifstream in(testing::sourcePath("tests/data/martin_moyce_1952_front.csv"));
  std::vector<std::pair<double, double>> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'T') continue;
    std::istringstream ss(line);
    double T, Z;
    char comma;
    ss >> T >> comma >> Z;
    out.emplace_back(T, Z);
  }
  return out;
}

// The rows of tests/data/koshizuka_oka_1996_front.csv whose source is `source`
// ("experiment" or "mps").
std::vector<std::pair<double, double>> koshizukaOka(const std::string& source) {
  std::ifstream in(testing::sourcePath("tests/data/koshizuka_oka_1996_front.csv"));
  std::vector<std::pair<double, double>> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("source,", 0) == 0) continue;
    std::istringstream ss(line);
    std::string name, T, Z;
    std::getline(ss, name, ',');
    std::getline(ss, T, ',');
    std::getline(ss, Z, ',');
    if (name == source) out.emplace_back(std::stod(T), std::stod(Z));
  }
  return out;
}

// cases/dambreak.json (column a x 2a, a = 0.05715 m, 40 particles across)
// against Martin & Moyce (1952), tests/data/martin_moyce_1952_front.csv.
class DamBreak : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Case c = testing::loadCase("cases/dambreak.json");
    c.numerics.t_end = 0.19;  // T = 3.5
    c.output.probe_interval = 0.001;
    Simulation sim(c);
    front_ = new Front;
    const RunSummary s = sim.run(*front_);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
    ASSERT_EQ(s.removed, 0);
  }
  static void TearDownTestSuite() { delete front_; }
  static double Z(double T) {
    const double a = 0.05715;
    return front_->at(T / std::sqrt(2.0 * 9.81 / a)) / a;
  }
  static Front* front_;
};
Front* DamBreak::front_ = nullptr;

// One run, three checks (one test, so that CTest runs the simulation once).
//
// 1. The front celerity dZ/dT between T = 1.2 and T = 3.35 is within 10 % of
//    the experiment's: it is set by the gravity-inertia balance and does not
//    depend on how the experiment's column was released.
// 2. Positions for T <= 3: SPH runs 15-20 % ahead of the experiment at every
//    resolution tried (20, 40, 80 particles across) and sound speed (15 and 40
//    sqrt(g 2a)), conserving energy to 2 % of the potential energy released:
//    the inviscid model on a free-slip bed against an experiment whose start
//    was delayed by the release of the column. The bound is 22 %; a wrong
//    gravity, pressure or wall term is off by far more (a stalled or
//    free-falling front by > 50 %). The 10 % is not met; see
//    docs/validation.md.
// 3. Positions for 0.5 <= T <= 3 against the MPS computation of Koshizuka &
//    Oka (1996), the same column and the same model (inviscid, nearly
//    incompressible, free-slip walls) by another particle method, which leads
//    the experiments as this solver does (their own experiment lags it by
//    9-24 %): within 4 %. Measured 0.8-2.3 %; their points are digitised to
//    about 0.02 in Z (1 % at Z = 2). Gravity 10 % low or 5 % high (the front's
//    clock off by 5 % or 2.5 %) gives -4.4 % or +4.9 % (computed from this
//    run's series): either fails. Before T = 0.5 the front has moved less than
//    0.2 a and the digitising error is a large part of it.
TEST_F(DamBreak, FrontMatchesMartinMoyce) {
  const auto ref = martinMoyce();
  ASSERT_EQ(ref.size(), 12u);
  const auto [T0, Z0] = ref[1];  // T = 1.219
  const auto [T1, Z1] = ref[4];  // T = 3.345
  const double exp_celerity = (Z1 - Z0) / (T1 - T0);
  const double sph_celerity = (Z(T1) - Z(T0)) / (T1 - T0);
  EXPECT_NEAR(sph_celerity, exp_celerity, 0.10 * exp_celerity);

  for (const auto& [T, Zref] : ref) {
    if (T > 3.0) continue;
    const double z = Z(T);
    EXPECT_GT(z, Zref) << "T = " << T << ": SPH is expected ahead of the experiment";
    EXPECT_LT((z - Zref) / Zref, 0.22)
        << "T = " << T << ": SPH Z = " << z << ", experiment " << Zref;
  }

  const auto mps = koshizukaOka("mps");
  ASSERT_EQ(mps.size(), 18u);
  int compared = 0;
  for (const auto& [T, Zref] : mps) {
    if (T < 0.5 || T > 3.0) continue;
    ++compared;
    const double z = Z(T);
    EXPECT_NEAR(z, Zref, 0.04 * Zref)
        << "T = " << T << ": SPH Z = " << z << ", MPS (Koshizuka & Oka 1996) " << Zref;
  }
  EXPECT_EQ(compared, 15);
  ASSERT_EQ(koshizukaOka("experiment").size(), 9u);  // docs/validation.md compares with it
}

}  // namespace
}  // namespace slidewave
