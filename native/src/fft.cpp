#include "fft.h"

#include <fftw3.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <map>
#include <mutex>
#include <stdexcept>
#include <utility>

namespace facesynth::detail {
namespace {

struct Plans {
  fftwf_plan forward = nullptr;
  fftwf_plan inverse = nullptr;
};

std::mutex planner_mutex;

// FFTW_MEASURE plans run about twice as fast as FFTW_ESTIMATE ones here, but are chosen by timing, so two
// processes could pick different algorithms and round differently. The chosen plans are therefore kept as
// FFTW "wisdom" in a cache file that every later process imports: frame N renders bit-identically whichever
// process renders it. FACESYNTH_FFT_PLANNER=estimate selects timing-free plans (no cache file) instead;
// FACESYNTH_FFT_WISDOM names the cache file (default ${XDG_CACHE_HOME:-~/.cache}/facesynth/fftw-wisdom).
struct Planner {
  unsigned flags = FFTW_MEASURE;
  std::string wisdom_path;
};

const Planner& planner() {
  static const Planner instance = [] {
    Planner p;
    const char* mode = std::getenv("FACESYNTH_FFT_PLANNER");
    if (mode && std::string(mode) == "estimate") {
      p.flags = FFTW_ESTIMATE;
      return p;
    }
    if (const char* path = std::getenv("FACESYNTH_FFT_WISDOM")) {
      p.wisdom_path = path;
    } else if (const char* cache = std::getenv("XDG_CACHE_HOME"); cache && *cache) {
      p.wisdom_path = std::string(cache) + "/facesynth/fftw-wisdom";
    } else if (const char* home = std::getenv("HOME"); home && *home) {
      p.wisdom_path = std::string(home) + "/.cache/facesynth/fftw-wisdom";
    }
    if (!p.wisdom_path.empty()) fftwf_import_wisdom_from_filename(p.wisdom_path.c_str());  // absent: fine
    return p;
  }();
  return instance;
}

// Saves the process's wisdom atomically; a cache that cannot be written only costs planning time later.
void save_wisdom(const std::string& path) {
  std::error_code error;
  const std::filesystem::path target(path);
  std::filesystem::create_directories(target.parent_path(), error);
  const std::string temporary = path + ".tmp" + std::to_string(::getpid());
  if (fftwf_export_wisdom_to_filename(temporary.c_str())) std::filesystem::rename(temporary, target, error);
  std::filesystem::remove(temporary, error);
}

// Plans live for the life of the process: a few sizes per session, a few hundred bytes each.
const Plans& plans_for(cv::Size size) {
  static std::map<std::pair<int, int>, Plans> cache;
  std::lock_guard<std::mutex> lock(planner_mutex);
  auto key = std::make_pair(size.height, size.width);
  auto found = cache.find(key);
  if (found != cache.end()) return found->second;
  const Planner& settings = planner();
  // Planning may overwrite the arrays, so it runs on scratch ones; arrays passed later need only FFTW's
  // SIMD alignment, which OpenCV's 64-byte-aligned allocations provide (checked at execution).
  const int columns = size.width / 2 + 1;
  float* real = fftwf_alloc_real(static_cast<size_t>(size.area()));
  fftwf_complex* complex = fftwf_alloc_complex(static_cast<size_t>(size.height) * columns);
  Plans plans;
  plans.forward = fftwf_plan_dft_r2c_2d(size.height, size.width, real, complex, settings.flags);
  plans.inverse = fftwf_plan_dft_c2r_2d(size.height, size.width, complex, real, settings.flags | FFTW_DESTROY_INPUT);
  fftwf_free(real);
  fftwf_free(complex);
  if (!plans.forward || !plans.inverse) throw std::runtime_error("FFTW could not plan a transform");
  if (!settings.wisdom_path.empty()) save_wisdom(settings.wisdom_path);
  return cache.emplace(key, plans).first->second;
}

bool fftw_aligned(const void* pointer) { return fftwf_alignment_of(static_cast<float*>(const_cast<void*>(pointer))) == 0; }

}  // namespace

void forward_fft(const cv::Mat& image, cv::Mat& spectrum) {
  CV_Assert(image.type() == CV_32FC1);
  cv::Mat input = image.isContinuous() && fftw_aligned(image.data) ? image : image.clone();
  spectrum.create(half_spectrum_size(image.size()), CV_32FC2);
  CV_Assert(spectrum.isContinuous() && fftw_aligned(spectrum.data));
  const Plans& plans = plans_for(image.size());
  fftwf_execute_dft_r2c(plans.forward, input.ptr<float>(), reinterpret_cast<fftwf_complex*>(spectrum.data));
}

void inverse_fft(cv::Mat& spectrum, cv::Size image_size, cv::Mat& image) {
  CV_Assert(spectrum.type() == CV_32FC2 && spectrum.size() == half_spectrum_size(image_size));
  CV_Assert(spectrum.isContinuous() && fftw_aligned(spectrum.data));
  image.create(image_size, CV_32FC1);
  CV_Assert(image.isContinuous() && fftw_aligned(image.data));
  const Plans& plans = plans_for(image_size);
  fftwf_execute_dft_c2r(plans.inverse, reinterpret_cast<fftwf_complex*>(spectrum.data), image.ptr<float>());
}

}  // namespace facesynth::detail
