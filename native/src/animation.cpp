#include <facesynth/animation.h>
#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>
#include <facesynth/video_writer.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <thread>

#include "lower_case.h"

namespace facesynth {

namespace {

std::pair<std::size_t, std::size_t> frame_indices(const FaceTrack& track, const FrameRange& range) {
  const int first_frame = track.frames.front().frame, last_frame = track.frames.back().frame;
  const int last = range.last < 0 ? last_frame : range.last;
  if (range.first > last)
    throw InvalidArgument("frames " + std::to_string(range.first) + ":" + std::to_string(last) +
                          ": the first is after the last");
  if (range.first < first_frame || last > last_frame)
    throw InvalidArgument("frames " + std::to_string(range.first) + ":" + std::to_string(last) +
                          " are not within the track's frames " + std::to_string(first_frame) + ":" +
                          std::to_string(last_frame));
  auto index_of = [&](int frame) {
    return static_cast<std::size_t>(std::lower_bound(track.frames.begin(), track.frames.end(), frame,
                                                     [](const TrackedFrame& f, int n) { return f.frame < n; }) -
                                    track.frames.begin());
  };
  return {index_of(range.first), index_of(last + 1)};
}

}  // namespace

std::vector<Points> animation_points(const FaceTrack& track, const Model& model, const FrameRange& range) {
  if (model.kind != ModelKind::photo) throw InvalidArgument("a performance animates a photo model, not a UV map");
  if (track.width != model.image_size.width || track.height != model.image_size.height)
    throw InvalidArgument("the track is of a " + std::to_string(track.width) + " by " + std::to_string(track.height) +
                          " image, the model's neutral is " + std::to_string(model.image_size.width) + " by " +
                          std::to_string(model.image_size.height) + ": retarget the track onto the model first");
  if (track.frames.empty() || track.tracked_count() == 0)
    throw InvalidArgument("the track has no tracked frame to animate from");
  const auto [begin, end] = frame_indices(track, range);
  const Points* held = nullptr;  // the last tracked frame before the range, else the track's first tracked one
  for (std::size_t i = begin; i-- > 0;)
    if (track.frames[i].points) {
      held = &*track.frames[i].points;
      break;
    }
  if (!held)
    for (const TrackedFrame& frame : track.frames)
      if (frame.points) {
        held = &*frame.points;
        break;
      }
  std::vector<Points> points;
  points.reserve(end - begin);
  for (std::size_t i = begin; i < end; ++i) {
    if (track.frames[i].points) held = &*track.frames[i].points;
    points.push_back(*held);
  }
  return points;
}

void animate(const Synthesizer& synthesizer, const FaceTrack& track, const SynthesisOptions& options,
             const FrameRange& range, const std::function<void(int, const cv::Mat&)>& sink,
             const ProgressCallback& progress, int workers) {
  check_synthesis_options(options);
  const std::vector<Points> points = animation_points(track, synthesizer.model(), range);
  const std::size_t begin = frame_indices(track, range).first;
  std::vector<Eigen::MatrixXd> frame_points(points.begin(), points.end());
  std::vector<int> frames;
  for (std::size_t i = 0; i < points.size(); ++i) frames.push_back(track.frames[begin + i].frame);
  animate_points(synthesizer, frame_points, frames, options, sink, progress, workers);
}

void animate_points(const Synthesizer& synthesizer, const std::vector<Eigen::MatrixXd>& points,
                    const std::vector<int>& frames, const SynthesisOptions& options,
                    const std::function<void(int, const cv::Mat&)>& sink, const ProgressCallback& progress,
                    int workers) {
  check_synthesis_options(options);
  if (frames.size() != points.size())
    throw InvalidArgument("animate: " + std::to_string(points.size()) + " frames of points but " +
                          std::to_string(frames.size()) + " frame numbers");
  const std::size_t count = points.size();
  const int threads = std::max(1, std::min<int>(workers > 0 ? workers : std::thread::hardware_concurrency(), 8));
  const std::size_t window = 2 * threads;  // frames synthesised ahead of the one being delivered

  std::mutex mutex;
  std::condition_variable changed;
  std::map<std::size_t, cv::Mat> ready;
  std::size_t next_to_start = 0, next_to_deliver = 0;
  std::exception_ptr failure;

  auto work = [&] {
    for (;;) {
      std::size_t index;
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock,
                     [&] { return failure || next_to_start >= count || next_to_start < next_to_deliver + window; });
        if (failure || next_to_start >= count) return;
        index = next_to_start++;
      }
      cv::Mat image;
      try {
        synthesizer.synthesize(points[index], options, image);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!failure) failure = std::current_exception();
        changed.notify_all();
        return;
      }
      std::lock_guard<std::mutex> lock(mutex);
      ready.emplace(index, std::move(image));
      changed.notify_all();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  // Delivery on the calling thread, so the sink may touch what only the caller may (files, Python).
  try {
    while (next_to_deliver < count) {
      cv::Mat image;
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return failure || ready.count(next_to_deliver); });
        if (failure) break;
        image = std::move(ready[next_to_deliver]);
        ready.erase(next_to_deliver);
      }
      sink(frames[next_to_deliver], image);
      if (progress) progress(double(next_to_deliver + 1) / count, "animating");
      std::lock_guard<std::mutex> lock(mutex);
      ++next_to_deliver;
      changed.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!failure) failure = std::current_exception();
    changed.notify_all();
  }
  for (std::thread& thread : pool) thread.join();
  if (failure) std::rethrow_exception(failure);
}

bool is_video_path(const std::filesystem::path& path) {
  const std::string extension = detail::lower_case(path.extension().string());
  return extension == ".mp4" || extension == ".mov" || extension == ".mkv";
}

int animate_to_file(const Synthesizer& synthesizer, const FaceTrack& track, const SynthesisOptions& options,
                    const FrameRange& range, const std::filesystem::path& out,
                    const std::optional<std::filesystem::path>& audio, const ProgressCallback& progress) {
  namespace fs = std::filesystem;
  check_synthesis_options(options);
  animation_points(track, synthesizer.model(), range);  // its checks, before anything is written
  int written = 0;
  if (is_video_path(out)) {
    std::optional<AudioSource> sound;
    if (audio) {
      std::error_code error;
      if (!fs::is_regular_file(*audio, error)) throw FileError(*audio, "no such file (the sound to add)");
      sound = AudioSource{*audio, track.frames[frame_indices(track, range).first].time};
    }
    VideoWriter writer(out, synthesizer.model().image_size, track.fps, sound);
    animate(
        synthesizer, track, options, range, [&](int, const cv::Mat& image) { writer.write(image), ++written; },
        progress);
    writer.finish();
    return written;
  }
  if (audio) throw InvalidArgument("sound (audio) can only be added to a video file (.mp4, .mov, .mkv), not a folder");
  const FrameSink write = frame_folder_sink(out, ".png", CV_8U);
  animate(
      synthesizer, track, options, range, [&](int frame, const cv::Mat& image) { write(frame, image), ++written; },
      progress);
  return written;
}

FrameSink frame_folder_sink(const std::filesystem::path& folder, const std::string& extension, int depth) {
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  check_destination(folder / ("frame_00000" + extension));
  return [folder, extension, depth](int frame, const cv::Mat& image) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d", frame);
    write_image(folder / (name + extension), image, depth);
  };
}

}  // namespace facesynth
