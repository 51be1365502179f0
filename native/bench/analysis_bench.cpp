// The whole offline analysis of 22 prototypes at 512 by 512 RGB (alignment, equalisation, segmentation,
// pyramid layers, statistics, save). Target (issue 3): <= 10 s on this 2-core machine.
// The prototypes are real: the 11 sample stills (scripts/install-deps) cropped to 576 by 576 and scaled to
// 512, and their 11 mirror images, each with dlib points (found once, outside the timing).
#include <facesynth/face_layout.h>
#include <facesynth/image_io.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/model.h>
#include <facesynth/model_file.h>

#include <benchmark/benchmark.h>
#include <chrono>
#include <map>
#include <opencv2/imgproc.hpp>

namespace {

using namespace facesynth;
namespace fs = std::filesystem;

const PrototypeSet& prototypes() {
  static const PrototypeSet set = [] {
    PrototypeSet s;
    const LandmarkDetector detector;
    std::vector<fs::path> faces;
    for (const auto& entry : fs::directory_iterator(FACESYNTH_SAMPLE_FACES))
      if (entry.path().filename().string().rfind("franck_", 0) == 0) faces.push_back(entry.path());
    std::sort(faces.begin(), faces.end());
    for (int mirror = 0; mirror < 2; ++mirror)
      for (const auto& path : faces) {
        cv::Mat image = read_image(path).pixels(cv::Rect(72, 0, 576, 576)).clone();
        cv::resize(image, image, cv::Size(512, 512), 0, 0, cv::INTER_AREA);
        if (mirror) cv::flip(image, image, 1);
        Prototype p;
        p.name = (mirror ? "mirror_" : "") + path.stem().string();
        p.image = image;
        p.points = detector.detect(image, p.name);
        s.prototypes.push_back(std::move(p));
      }
    s.metadata.symmetric_pairs = dlib68_symmetric_pairs();
    return s;
  }();
  return set;
}

void BM_Analysis22At512(benchmark::State& state) {
  const PrototypeSet& set = prototypes();
  const fs::path out = fs::temp_directory_path() / "facesynth-bench.fsm";
  std::map<std::string, double> seconds;
  for (auto _ : state) {
    auto last = std::chrono::steady_clock::now();
    std::string current = "load";
    const auto progress = [&](double, const std::string& stage) {
      const auto now = std::chrono::steady_clock::now();
      seconds[current] += std::chrono::duration<double>(now - last).count();
      current = stage.substr(0, stage.find(' '));
      last = now;
    };
    const Model model = analyze(set, {}, progress);
    const auto before_save = std::chrono::steady_clock::now();
    save_model(model, out);
    seconds["save"] += std::chrono::duration<double>(std::chrono::steady_clock::now() - before_save).count();
    state.counters["regions"] = model.segmentation.region_count;
    state.counters["memory_ratio"] = double(model.resident_bytes()) / double(model.prototype_bytes);
  }
  for (const auto& [stage, total] : seconds)
    if (stage != "done" && stage != "load") state.counters[stage + "_s"] = total / double(state.iterations());
  fs::remove(out);
}

}  // namespace

BENCHMARK(BM_Analysis22At512)->Unit(benchmark::kSecond)->Iterations(3);
