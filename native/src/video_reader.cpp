#include <facesynth/errors.h>
#include <facesynth/video_reader.h>

#include "video_decoder_plugin.h"

#include <dlfcn.h>
#include <link.h>

#include <mutex>
#include <string>
#include <system_error>
#include <vector>

namespace facesynth {
namespace {

constexpr const char* kPluginName = "libfacesynth_video.so";
using OpenFunction = decltype(&facesynth_video_open);

// The directories the loader searches for this object (the module or program the core is linked into): its
// RUNPATH, LD_LIBRARY_PATH and the system's. Asked of glibc itself (dlinfo RTLD_DI_SERINFO), because a dlopen
// by bare name searches the RUNPATH of its caller, and under AddressSanitizer that caller is the sanitizer's
// interceptor, not this object.
std::vector<std::string> own_search_path() {
  std::vector<std::string> directories;
  Dl_info info;
  if (!dladdr(reinterpret_cast<void*>(&own_search_path), &info) || !info.dli_fname) return directories;
  void* self = dlopen(info.dli_fname, RTLD_LAZY | RTLD_NOLOAD);
  if (!self) self = dlopen(nullptr, RTLD_LAZY);  // the main program, which the loader knows by no name
  if (!self) return directories;
  Dl_serinfo size;
  if (dlinfo(self, RTLD_DI_SERINFOSIZE, &size) == 0) {
    std::vector<char> buffer(size.dls_size);
    auto* paths = reinterpret_cast<Dl_serinfo*>(buffer.data());
    *paths = size;
    if (dlinfo(self, RTLD_DI_SERINFO, paths) == 0)
      for (unsigned i = 0; i < paths->dls_cnt; ++i) directories.push_back(paths->dls_serpath[i].dls_name);
  }
  dlclose(self);
  return directories;
}

void* load_plugin(std::string& reason) {
  if (void* handle = dlopen(kPluginName, RTLD_NOW | RTLD_LOCAL)) return handle;
  const char* first = dlerror();
  reason = first ? first : kPluginName;
  for (const std::string& directory : own_search_path()) {
    const std::string path = directory + "/" + kPluginName;
    std::error_code error;
    if (!std::filesystem::exists(path, error)) continue;
    if (void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL)) return handle;
    const char* why = dlerror();
    reason = why ? why : path;  // found but not loadable: FFmpeg's libraries missing, say
  }
  return nullptr;
}

// The plugin is loaded once per process and never unloaded (decoders may outlive any one reader).
OpenFunction plugin_entry(const std::filesystem::path& video) {
  static std::once_flag once;
  static OpenFunction entry = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    std::string reason;
    void* handle = load_plugin(reason);
    if (!handle) {
      failure = "cannot read videos: the FFmpeg decoder plugin did not load (" + reason +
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
