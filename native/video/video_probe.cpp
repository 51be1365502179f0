// facesynth_video_probe PLUGIN.so VIDEO: decodes every frame of VIDEO with one decoder plugin and prints what
// it read (frames, size, rate, the last frame's time, the mean of every byte), so a plugin can be checked on
// a system that has nothing else of facesynth's: scripts/test-portable's Debian 11. Not in the zip.
#include "../src/video_decoder_plugin.h"

#include <dlfcn.h>

#include <cstdio>
#include <memory>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: facesynth_video_probe PLUGIN.so VIDEO\n");
    return 2;
  }
  void* plugin = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (!plugin) {
    std::fprintf(stderr, "facesynth_video_probe: %s\n", dlerror());
    return 1;
  }
  auto open = reinterpret_cast<decltype(&facesynth_video_open)>(dlsym(plugin, "facesynth_video_open"));
  if (!open) {
    std::fprintf(stderr, "facesynth_video_probe: %s has no facesynth_video_open\n", argv[1]);
    return 1;
  }
  char problem[512] = {};
  std::unique_ptr<facesynth::video_plugin::Decoder> decoder(
      open(facesynth::video_plugin::kInterfaceVersion, argv[2], problem, sizeof problem));
  if (!decoder) {
    std::fprintf(stderr, "facesynth_video_probe: %s: %s\n", argv[2], problem);
    return 1;
  }
  const int width = decoder->width(), height = decoder->height();
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(width) * height * 3);
  long long frames = 0;
  double sum = 0.0, time = 0.0;
  int status;
  while ((status = decoder->next(rgb.data(), width * 3, &time)) == 1) {
    ++frames;
    for (std::uint8_t byte : rgb) sum += byte;
  }
  if (status < 0) {
    std::fprintf(stderr, "facesynth_video_probe: %s: frame %lld: %s\n", argv[2], frames, decoder->error());
    return 1;
  }
  std::printf("frames %lld size %dx%d fps %.4f last %.4f mean %.4f\n", frames, width, height, decoder->fps(), time,
              frames ? sum / (double(frames) * rgb.size()) : 0.0);
  return 0;
}
