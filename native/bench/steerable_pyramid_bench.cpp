// Build and collapse of the steerable pyramid (3 levels, 4 orientations) on one core.
// Target (issue 2): build + collapse of a 1024² gray image <= 55 ms.
#include <facesynth/steerable_pyramid.h>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

namespace {

cv::Mat noise_image(int side) {
  cv::Mat image(side, side, CV_32FC1);
  cv::RNG rng(7);
  rng.fill(image, cv::RNG::UNIFORM, 0.0, 1.0);
  return image;
}

// Steady state of an animation or analysis loop: one pyramid object rebuilt, one output buffer.
void BM_BuildAndCollapse(benchmark::State& state) {
  const cv::Mat image = noise_image(int(state.range(0)));
  cv::Mat out;
  facesynth::SteerablePyramid pyramid(image);  // warms the FFT plan and mask caches
  for (auto _ : state) {
    pyramid.build(image);
    pyramid.reconstruct(out);
    benchmark::DoNotOptimize(out.data);
  }
}

// The same with a fresh pyramid and output every time (pays for allocating every band).
void BM_BuildAndCollapseFresh(benchmark::State& state) {
  const cv::Mat image = noise_image(int(state.range(0)));
  facesynth::SteerablePyramid warm(image);
  for (auto _ : state) {
    const facesynth::SteerablePyramid pyramid(image);
    const cv::Mat out = pyramid.reconstruct();
    benchmark::DoNotOptimize(out.data);
  }
}

void BM_Build(benchmark::State& state) {
  const cv::Mat image = noise_image(int(state.range(0)));
  facesynth::SteerablePyramid pyramid(image);
  for (auto _ : state) {
    pyramid.build(image);
    benchmark::DoNotOptimize(pyramid.lowpass().data);
  }
}

void BM_Collapse(benchmark::State& state) {
  const facesynth::SteerablePyramid pyramid(noise_image(int(state.range(0))));
  cv::Mat out;
  pyramid.reconstruct(out);
  for (auto _ : state) {
    pyramid.reconstruct(out);
    benchmark::DoNotOptimize(out.data);
  }
}

// The collapse step synthesis runs per frame and channel: a 512² partial sum doubled into a 1024² one.
void BM_AddUpsampledTwice(benchmark::State& state) {
  const int side = int(state.range(0));
  const cv::Mat coarse = noise_image(side / 2);
  cv::Mat fine = cv::Mat::zeros(side, side, CV_32FC1);
  for (auto _ : state) {
    facesynth::add_upsampled_twice(coarse, fine);
    benchmark::DoNotOptimize(fine.data);
  }
}

}  // namespace

BENCHMARK(BM_BuildAndCollapse)->Arg(512)->Arg(1024)->Arg(2048)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildAndCollapseFresh)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Build)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Collapse)->Arg(1024)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AddUpsampledTwice)->Arg(1024)->Unit(benchmark::kMillisecond);
