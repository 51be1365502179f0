#include <facesynth/errors.h>
#include <facesynth/one_euro_filter.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace facesynth {
namespace {

Eigen::VectorXd value(double x) { return Eigen::VectorXd::Constant(1, x); }

TEST(OneEuroFilter, FirstSamplePassesAndAConstantStaysPut) {
  OneEuroFilter filter({1.0, 0.5, 1.0});
  EXPECT_DOUBLE_EQ(filter.filter(value(3.0), 0.0)[0], 3.0);
  for (int i = 1; i < 50; ++i) EXPECT_DOUBLE_EQ(filter.filter(value(3.0), i / 25.0)[0], 3.0);
}

TEST(OneEuroFilter, AtRestItIsTheFirstOrderLowPassOfTheMinimumCutoff) {
  // beta 0: a fixed cutoff f_c, so a step from 0 to 1 reaches 1 - (1 - alpha)^n after n samples.
  const double period = 0.04, cutoff = 1.0;
  OneEuroFilter filter({cutoff, 0.0, 1.0});
  filter.filter(value(0.0), 0.0);
  const double alpha = 1.0 / (1.0 + 1.0 / (2.0 * M_PI * cutoff) / period);
  for (int n = 1; n <= 10; ++n)
    EXPECT_NEAR(filter.filter(value(1.0), n * period)[0], 1.0 - std::pow(1.0 - alpha, n), 1e-12);
}

TEST(OneEuroFilter, SpeedRaisesTheCutoffSoAFastMoveLagsLess) {
  auto lag_after_ramp = [](double beta) {
    OneEuroFilter filter({1.0, beta, 1.0});
    double out = 0.0;
    for (int i = 0; i <= 25; ++i) out = filter.filter(value(10.0 * i / 25.0), i / 25.0)[0];  // 10 units/s
    return 10.0 - out;
  };
  EXPECT_LT(lag_after_ramp(1.0), 0.5 * lag_after_ramp(0.0));
}

TEST(OneEuroFilter, JitterAtRestShrinksAndResetForgetsTheHistory) {
  std::mt19937 random(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  OneEuroFilter filter({1.0, 0.01, 1.0});
  double raw = 0.0, filtered = 0.0;
  for (int i = 0; i < 500; ++i) {
    const double sample = noise(random);
    const double out = filter.filter(value(sample), i / 25.0)[0];
    if (i >= 100) raw += sample * sample, filtered += out * out;
  }
  EXPECT_LT(filtered, 0.25 * raw);
  filter.reset();
  EXPECT_DOUBLE_EQ(filter.filter(value(42.0), 0.0)[0], 42.0);  // times may start again after reset
}

TEST(OneEuroFilter, BadParametersAndTimesAreRefusedWithTheLimit) {
  EXPECT_THROW(OneEuroFilter({0.0, 0.1, 1.0}), InvalidArgument);
  EXPECT_THROW(OneEuroFilter({1.0, -1.0, 1.0}), InvalidArgument);
  EXPECT_THROW(OneEuroFilter({1.0, 0.1, NAN}), InvalidArgument);
  OneEuroFilter filter({1.0, 0.1, 1.0});
  filter.filter(value(0.0), 1.0);
  try {
    filter.filter(value(0.0), 1.0);
    FAIL() << "a repeated time was accepted";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("increasing times"), std::string::npos) << error.what();
  }
  EXPECT_THROW(filter.filter(Eigen::VectorXd::Zero(2), 2.0), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
