#include <facesynth/errors.h>
#include <facesynth/video_reader.h>

#include "ffmpeg_program_decoder.h"
#include "video_decoder_plugin.h"

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

namespace facesynth {
namespace {

// libfacesynth_video_avformat<MAJOR>.so: one plugin per FFmpeg release, each linking that release's libraries.
constexpr const char* kPluginPrefix = "libfacesynth_video_avformat";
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

struct PluginFile {
  int major;
  std::filesystem::path path;
};

// Every plugin in the search path, newest FFmpeg first; of two with one name, the one the loader would find.
std::vector<PluginFile> plugin_files() {
  std::vector<PluginFile> found;
  for (const std::string& directory : own_search_path()) {
    std::error_code error;
    for (std::filesystem::directory_iterator entry(directory, error), end; !error && entry != end;
         entry.increment(error)) {
      const std::string name = entry->path().filename().string();
      const std::size_t prefix = std::string_view(kPluginPrefix).size();
      if (name.compare(0, prefix, kPluginPrefix) != 0 || name.size() <= prefix + 3 ||
          name.compare(name.size() - 3, 3, ".so") != 0)
        continue;
      const std::string digits = name.substr(prefix, name.size() - 3 - prefix);
      if (digits.empty() || digits.size() > 3 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
      const bool seen = std::any_of(found.begin(), found.end(),
                                    [&](const PluginFile& file) { return file.path.filename() == name; });
      if (!seen) found.push_back({std::stoi(digits), entry->path()});
    }
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const PluginFile& a, const PluginFile& b) { return a.major > b.major; });
  return found;
}

// The first plugin whose FFmpeg libraries load; else nullptr, with why each one did not in `reasons`.
OpenFunction load_plugin(std::vector<std::string>& reasons) {
  const std::vector<PluginFile> files = plugin_files();
  if (files.empty()) reasons.push_back(std::string("no ") + kPluginPrefix + "*.so beside the module");
  for (const PluginFile& file : files) {
    void* handle = dlopen(file.path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      reasons.push_back(why ? why : file.path.string());  // FFmpeg's libraries of that release missing, say
      continue;
    }
    if (auto entry = reinterpret_cast<OpenFunction>(dlsym(handle, "facesynth_video_open"))) return entry;
    reasons.push_back(file.path.string() + " has no facesynth_video_open");
    dlclose(handle);
  }
  return nullptr;
}

// The plugin is looked for once per process and never unloaded (decoders may outlive any one reader). nullptr
// when none loads; `failure` then says why, for the message should the ffmpeg program be missing too.
OpenFunction plugin_entry(std::string& failure) {
  static std::once_flag once;
  static OpenFunction entry = nullptr;
  static std::string reasons_text;
  std::call_once(once, [] {
    std::vector<std::string> reasons;
    entry = load_plugin(reasons);
    for (const std::string& reason : reasons) reasons_text += (reasons_text.empty() ? "" : "; ") + reason;
  });
  failure = reasons_text;
  return entry;
}

std::string no_decoder_message(const std::string& plugins, const std::string& program) {
  return "cannot read videos: no FFmpeg decoder plugin loaded (" + plugins + ") and " + program +
         ". Either install FFmpeg's libraries of a release the plugins are built for (libavformat61 and "
         "libswscale8: Debian 13, Ubuntu 24.10+; libavformat59 and libswscale6: Debian 12; libavformat58 and "
         "libswscale5: Debian 11, Ubuntu 20.04 and 22.04), or the ffmpeg program of any release (package ffmpeg), "
         "or import a TRACK.json made by `facesynth track` elsewhere";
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
  std::string plugins_failure;
  if (OpenFunction open = plugin_entry(plugins_failure)) {
    char problem[512] = {};
    impl_->decoder.reset(open(video_plugin::kInterfaceVersion, video.c_str(), problem, sizeof problem));
    if (!impl_->decoder) throw FileError(video, problem);
  } else {
    std::string reason;
    bool missing = false;
    impl_->decoder = detail::open_with_ffmpeg_program(video, reason, missing);
    if (!impl_->decoder) throw FileError(video, missing ? no_decoder_message(plugins_failure, reason) : reason);
  }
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
