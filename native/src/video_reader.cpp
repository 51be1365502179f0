#include <facesynth/errors.h>
#include <facesynth/video_reader.h>

#include "video_decoder_plugin.h"

#include <dlfcn.h>

#include <mutex>
#include <string>
#include <system_error>

namespace facesynth {
namespace {

constexpr const char* kPluginName = "libfacesynth_video.so";
using OpenFunction = decltype(&facesynth_video_open);

// The plugin is loaded once per process and never unloaded (decoders may outlive any one reader).
OpenFunction plugin_entry(const std::filesystem::path& video) {
  static std::once_flag once;
  static OpenFunction entry = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    void* handle = dlopen(kPluginName, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* reason = dlerror();
      failure = std::string("cannot read videos: the FFmpeg decoder plugin did not load (") +
                (reason ? reason : kPluginName) +
                "); it needs FFmpeg's libavformat, libavcodec, libswscale and libavutil, which Blender on Debian "
                "brings (packages libavformat59 and libswscale6 on Debian 12, libavformat61 and libswscale8 on "
                "Debian 13); a TRACK.json made by `facesynth track` elsewhere can be imported instead";
      return;
    }
    entry = reinterpret_cast<OpenFunction>(dlsym(handle, "facesynth_video_open"));
    if (!entry) failure = std::string("cannot read videos: ") + kPluginName + " has no facesynth_video_open";
  });
  if (!entry) throw FileError(video, failure);
  return entry;
}

}  // namespace

struct VideoReader::Impl {
  std::filesystem::path path;
  std::unique_ptr<video_plugin::Decoder> decoder;
  VideoInfo info;
  std::int64_t frames_read = 0;
};

VideoReader::VideoReader(const std::filesystem::path& video) : impl_(std::make_unique<Impl>()) {
  impl_->path = video;
  std::error_code error;
  if (!std::filesystem::exists(video, error)) throw FileError(video, "no such file");
  if (std::filesystem::is_directory(video, error)) throw FileError(video, "is a folder, not a video");
  OpenFunction open = plugin_entry(video);
  char problem[512] = {};
  impl_->decoder.reset(open(video_plugin::kInterfaceVersion, video.c_str(), problem, sizeof problem));
  if (!impl_->decoder) throw FileError(video, problem);
  impl_->info = {impl_->decoder->width(), impl_->decoder->height(), impl_->decoder->fps(),
                 impl_->decoder->frame_count_estimate()};
}

VideoReader::~VideoReader() = default;
VideoReader::VideoReader(VideoReader&&) noexcept = default;
VideoReader& VideoReader::operator=(VideoReader&&) noexcept = default;

const VideoInfo& VideoReader::info() const { return impl_->info; }
const std::filesystem::path& VideoReader::path() const { return impl_->path; }

bool VideoReader::read(cv::Mat& rgb, double& time) {
  rgb.create(impl_->info.height, impl_->info.width, CV_8UC3);
  const int status = impl_->decoder->next(rgb.data, static_cast<std::ptrdiff_t>(rgb.step), &time);
  if (status < 0)
    throw FileError(impl_->path, "frame " + std::to_string(impl_->frames_read) + ": " + impl_->decoder->error());
  if (status == 0) return false;
  ++impl_->frames_read;
  return true;
}

}  // namespace facesynth
