// Feature-based warp: TPS map evaluation and Lanczos-4 remap at 1024 by 1280 with 68 + 7 + 24 points.
#include <facesynth/warp.h>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <vector>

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

// Planes resampled through a head-pose-like map (3 degrees, 2 % zoom: every tap phase differs from its
// neighbour's, as in a real post-warp), at 1024 by 1024: arg = channels (remap_image splits them into planes first).
const cv::Size kPlaneSize(1024, 1024);

cv::Mat head_pose_map() {
  cv::Mat map(kPlaneSize, CV_32FC2);
  const double angle = 3 * CV_PI / 180, zoom = 1.02, c = zoom * std::cos(angle), s = zoom * std::sin(angle);
  for (int y = 0; y < kPlaneSize.height; ++y)
    for (int x = 0; x < kPlaneSize.width; ++x) {
      const double dx = x - 512.0, dy = y - 512.0;
      map.at<cv::Vec2f>(y, x) = cv::Vec2f(float(512 + c * dx - s * dy), float(512 + s * dx + c * dy));
    }
  return map;
}

void BM_RemapPlanes(benchmark::State& state) {
  cv::Mat image(kPlaneSize, CV_32FC(int(state.range(0))));
  cv::randu(image, 0.0, 1.0);
  const cv::Mat map = head_pose_map();
  cv::Mat out;
  for (auto _ : state) {
    facesynth::remap_image(image, map, out);
    benchmark::DoNotOptimize(out.data);
  }
}

// The resampling floor of the cheapest colour design the post-warp could have (luminance at full size, two
// chroma planes at half size: 4:2:0), at 1024 by 1024 through the head-pose map: what a 1024² RGB frame would
// cost to resample with Lanczos-4 if detail lived on luminance only. arg: 1 luminance, 2 chroma, 3 both.
void BM_RemapLumaAndHalfChroma(benchmark::State& state) {
  const cv::Size half(kPlaneSize.width / 2, kPlaneSize.height / 2);
  // Each plane on its own: one plane takes the remap's fastest path (four pixels per kernel call).
  cv::Mat luma(kPlaneSize, CV_32FC1), chroma_u(half, CV_32FC1), chroma_v(half, CV_32FC1);
  for (cv::Mat* plane : {&luma, &chroma_u, &chroma_v}) cv::randu(*plane, 0.0, 1.0);
  const cv::Mat map = head_pose_map();
  cv::Mat half_map;
  cv::resize(map, half_map, half, 0, 0, cv::INTER_NEAREST);
  half_map *= 0.5;
  cv::Mat luma_out, u_out, v_out;
  for (auto _ : state) {
    if (state.range(0) & 1) facesynth::remap_image(luma, map, luma_out);
    if (state.range(0) & 2) facesynth::remap_image(chroma_u, half_map, u_out);
    if (state.range(0) & 2) facesynth::remap_image(chroma_v, half_map, v_out);
    benchmark::DoNotOptimize(luma_out.data);
    benchmark::DoNotOptimize(v_out.data);
  }
  state.SetLabel(state.range(0) == 1 ? "luminance 1024²" : state.range(0) == 2 ? "chroma 2 x 512²" : "both");
}

// The reference: OpenCV's own Lanczos-4 remap of the same interleaved image through the same map (arg =
// channels), on as many threads as OpenCV's pool has (one under taskset -c 1).
void BM_OpenCvRemapLanczos4(benchmark::State& state) {
  cv::Mat image(kPlaneSize, CV_32FC(int(state.range(0)))), out;
  cv::randu(image, 0.0, 1.0);
  const cv::Mat map = head_pose_map();
  for (auto _ : state) {
    cv::remap(image, out, map, cv::noArray(), cv::INTER_LANCZOS4, cv::BORDER_REFLECT_101);
    benchmark::DoNotOptimize(out.data);
  }
}

}  // namespace

BENCHMARK(BM_RemapPlanes)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WarpMap)->Arg(1)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Remap)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RemapLumaAndHalfChroma)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenCvRemapLanczos4)->Arg(1)->Arg(3)->Unit(benchmark::kMillisecond);
