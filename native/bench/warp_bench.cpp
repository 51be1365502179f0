// Feature-based warp: TPS map evaluation and Lanczos-4 remap at 1024 by 1280 with 68 + 7 + 24 points.
#include <facesynth/warp.h>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

namespace {

facesynth::Points random_points(int count, cv::Size size, double jitter, unsigned seed) {
  cv::RNG rng(seed);
  facesynth::Points points(count, 2);
  for (int i = 0; i < count; ++i) {
    points(i, 0) = rng.uniform(0.2, 0.8) * size.width + jitter * rng.gaussian(1.0);
    points(i, 1) = rng.uniform(0.2, 0.8) * size.height + jitter * rng.gaussian(1.0);
  }
  return points;
}

const cv::Size kSize(1024, 1280);

void BM_WarpMap(benchmark::State& state) {
  const facesynth::Points target = random_points(99, kSize, 0, 1);
  facesynth::Points source = target + random_points(99, kSize, 5, 2) - random_points(99, kSize, 0, 2);
  facesynth::WarpOptions options;
  options.grid_step = int(state.range(0));
  cv::Mat map;
  for (auto _ : state) {
    facesynth::warp_map(target, source, kSize, options, map);
    benchmark::DoNotOptimize(map.data);
  }
}

void BM_Remap(benchmark::State& state) {
  cv::Mat image(kSize, CV_32FC3), map(kSize, CV_32FC2), out;
  cv::RNG(3).fill(image, cv::RNG::UNIFORM, 0.0, 1.0);
  for (int y = 0; y < kSize.height; ++y)
    for (int x = 0; x < kSize.width; ++x) map.at<cv::Vec2f>(y, x) = cv::Vec2f(x + 0.3f, y - 0.2f);
  for (auto _ : state) {
    facesynth::remap_image(image, map, out);
    benchmark::DoNotOptimize(out.data);
  }
}

}  // namespace

BENCHMARK(BM_WarpMap)->Arg(1)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Remap)->Unit(benchmark::kMillisecond);
