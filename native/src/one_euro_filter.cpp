#include <facesynth/errors.h>
#include <facesynth/one_euro_filter.h>

#include <cmath>
#include <string>

namespace facesynth {
namespace {

// alpha = 1 / (1 + tau / T), tau = 1 / (2 pi f_c); one per channel when the cutoffs differ.
Eigen::ArrayXd smoothing_factor(const Eigen::ArrayXd& cutoff, double period) {
  const Eigen::ArrayXd tau = 1.0 / (2.0 * M_PI * cutoff);
  return 1.0 / (1.0 + tau / period);
}

}  // namespace

OneEuroFilter::OneEuroFilter(const OneEuroParameters& parameters) : parameters_(parameters) {
  auto positive = [](double value) { return std::isfinite(value) && value > 0.0; };
  if (!positive(parameters.min_cutoff))
    throw InvalidArgument("min_cutoff must be a finite number > 0 Hz, got " + std::to_string(parameters.min_cutoff));
  if (!positive(parameters.derivative_cutoff))
    throw InvalidArgument("derivative_cutoff must be a finite number > 0 Hz, got " +
                          std::to_string(parameters.derivative_cutoff));
  if (!(std::isfinite(parameters.beta) && parameters.beta >= 0.0))
    throw InvalidArgument("beta must be a finite number >= 0, got " + std::to_string(parameters.beta));
}

void OneEuroFilter::reset() { started_ = false; }

Eigen::VectorXd OneEuroFilter::filter(const Eigen::VectorXd& sample, double time) {
  if (!started_) {
    started_ = true;
    last_time_ = time;
    value_ = sample;
    speed_ = Eigen::VectorXd::Zero(sample.size());
    return value_;
  }
  if (sample.size() != value_.size())
    throw InvalidArgument("the One Euro filter was fed " + std::to_string(value_.size()) + " channels, now " +
                          std::to_string(sample.size()));
  const double period = time - last_time_;
  if (!(period > 0.0))
    throw InvalidArgument("the One Euro filter needs increasing times, got " + std::to_string(time) + " after " +
                          std::to_string(last_time_));
  last_time_ = time;
  const Eigen::ArrayXd derivative_alpha =
      smoothing_factor(Eigen::ArrayXd::Constant(sample.size(), parameters_.derivative_cutoff), period);
  speed_ = (derivative_alpha * (sample - value_).array() / period + (1.0 - derivative_alpha) * speed_.array()).matrix();
  const Eigen::ArrayXd alpha =
      smoothing_factor(parameters_.min_cutoff + parameters_.beta * speed_.array().abs(), period);
  value_ = (alpha * sample.array() + (1.0 - alpha) * value_.array()).matrix();
  return value_;
}

}  // namespace facesynth
