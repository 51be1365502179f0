// OpenEXR through its own library: decode_exr (image_decoders.h) and encode_exr (image_encoders.h).
#include "image_decoders.h"
#include "image_encoders.h"

#include <facesynth/errors.h>

#include <ImathBox.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

namespace facesynth::detail {
namespace {

// The file's bytes, already read (and their header checked), as an OpenEXR input stream.
class MemoryStream : public Imf::IStream {
 public:
  explicit MemoryStream(std::string_view bytes) : Imf::IStream("memory"), bytes_(bytes) {}

  bool isMemoryMapped() const override { return true; }

  char* readMemoryMapped(int count) override {
    check(count);
    char* start = const_cast<char*>(bytes_.data()) + position_;
    position_ += static_cast<uint64_t>(count);
    return start;
  }

  bool read(char out[], int count) override {
    check(count);
    std::memcpy(out, bytes_.data() + position_, static_cast<size_t>(count));
    position_ += static_cast<uint64_t>(count);
    return position_ < bytes_.size();
  }

  uint64_t tellg() override { return position_; }
  void seekg(uint64_t position) override { position_ = position; }

 private:
  void check(int count) const {
    if (count < 0 || position_ > bytes_.size() || static_cast<uint64_t>(count) > bytes_.size() - position_)
      throw std::runtime_error("the file ends early");
  }

  std::string_view bytes_;
  uint64_t position_ = 0;
};

// The channels facesynth reads, in order: R, G, B when all three exist, else Y, else the only channel.
std::vector<std::string> colour_channels(const Imf::ChannelList& channels, const std::filesystem::path& path) {
  if (channels.findChannel("R") && channels.findChannel("G") && channels.findChannel("B")) return {"R", "G", "B"};
  if (channels.findChannel("Y")) return {"Y"};
  std::vector<std::string> names;
  for (auto channel = channels.begin(); channel != channels.end(); ++channel) names.emplace_back(channel.name());
  if (names.size() == 1) return names;
  std::string listed;
  for (const std::string& name : names) listed += (listed.empty() ? "" : ", ") + name;
  throw FileError(path, "EXR has no R, G, B or Y channel to read (it has " + (listed.empty() ? "none" : listed) + ")");
}

}  // namespace

cv::Mat decode_exr(std::string_view bytes, const std::filesystem::path& path) {
  try {
    MemoryStream stream(bytes);
    Imf::InputFile file(stream);
    const Imath::Box2i window = file.header().dataWindow();
    const int width = window.max.x - window.min.x + 1, height = window.max.y - window.min.y + 1;
    const std::vector<std::string> names = colour_channels(file.header().channels(), path);
    for (const std::string& name : names)
      if (const Imf::Channel* channel = file.header().channels().findChannel(name);
          channel->xSampling != 1 || channel->ySampling != 1)
        throw FileError(path, "EXR channel " + name + " is subsampled, which facesynth does not read");
    const int count = static_cast<int>(names.size());
    cv::Mat pixels(height, width, CV_32FC(count));
    Imf::FrameBuffer frame;
    const size_t x_stride = sizeof(float) * count, y_stride = pixels.step;
    for (int c = 0; c < count; ++c)
      frame.insert(names[c], Imf::Slice::Make(Imf::FLOAT, pixels.ptr<float>() + c, window, x_stride, y_stride));
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
    return pixels;
  } catch (const FileError&) {
    throw;
  } catch (const std::exception& failure) {
    throw FileError(path, std::string("corrupt EXR: ") + failure.what());
  }
}

void encode_exr(const cv::Mat& pixels, const std::filesystem::path& path) {
  try {
    Imf::Header header(pixels.cols, pixels.rows);
    header.compression() = Imf::ZIP_COMPRESSION;
    const std::vector<std::string> names = pixels.channels() == 3 ? std::vector<std::string>{"R", "G", "B"}
                                                                  : std::vector<std::string>{"Y"};
    for (const std::string& name : names) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(path.string().c_str(), header);
    Imf::FrameBuffer frame;
    for (size_t c = 0; c < names.size(); ++c)
      frame.insert(names[c], Imf::Slice(Imf::FLOAT, const_cast<char*>(pixels.ptr<char>()) + c * sizeof(float),
                                        sizeof(float) * names.size(), pixels.step));
    file.setFrameBuffer(frame);
    file.writePixels(pixels.rows);
  } catch (const std::exception& failure) {  // OpenEXR's own (Iex) and the standard library's
    throw std::runtime_error(std::string("EXR encoder: ") + failure.what());
  }
}

}  // namespace facesynth::detail
