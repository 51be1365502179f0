// The video decoder plugin (libfacesynth_video_avformat<MAJOR>.so): FFmpeg's libavformat demuxes, libavcodec
// decodes the best video stream and libswscale converts each frame to packed RGB. See src/video_decoder_plugin.h
// for why this is a plugin. Builds against FFmpeg 4.3 (libavformat 58) to 7.1 (61).
#include "../src/video_decoder_plugin.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include <cmath>
#include <cstring>
#include <string>

namespace {

std::string av_error_text(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, text, sizeof text);
  return text;
}

class FfmpegDecoder final : public facesynth::video_plugin::Decoder {
 public:
  ~FfmpegDecoder() override {
    sws_freeContext(scaler_);
    av_frame_free(&frame_);
    av_packet_free(&packet_);
    avcodec_free_context(&codec_);
    avformat_close_input(&format_);
  }

  // Returns an empty string on success, else the reason.
  std::string open(const char* path) {
    if (int code = avformat_open_input(&format_, path, nullptr, nullptr); code < 0)
      return "not a video FFmpeg can read (" + av_error_text(code) + ")";
    if (int code = avformat_find_stream_info(format_, nullptr); code < 0)
      return "no stream information (" + av_error_text(code) + ")";
#if LIBAVFORMAT_VERSION_MAJOR < 59
    AVCodec* decoder = nullptr;  // FFmpeg 4's av_find_best_stream hands back a non-const decoder
#else
    const AVCodec* decoder = nullptr;
#endif
    stream_ = av_find_best_stream(format_, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
    if (stream_ < 0 || !decoder) return "no video stream in the file";
    const AVStream* stream = format_->streams[stream_];
    codec_ = avcodec_alloc_context3(decoder);
    if (!codec_ || avcodec_parameters_to_context(codec_, stream->codecpar) < 0) return "cannot set up the decoder";
    if (int code = avcodec_open2(codec_, decoder, nullptr); code < 0)
      return std::string("cannot open the ") + decoder->name + " decoder (" + av_error_text(code) + ")";
    if (codec_->width <= 0 || codec_->height <= 0) return "the video stream has no frame size";
    frame_ = av_frame_alloc();
    packet_ = av_packet_alloc();
    if (!frame_ || !packet_) return "out of memory";
    const AVRational rate = stream->avg_frame_rate.num > 0 ? stream->avg_frame_rate : stream->r_frame_rate;
    fps_ = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
    if (!(fps_ > 0.0) || !std::isfinite(fps_)) return "the video stream has no frame rate";
    if (stream->nb_frames > 0) {
      frames_ = stream->nb_frames;
    } else if (stream->duration > 0) {
      frames_ = std::llround(stream->duration * av_q2d(stream->time_base) * fps_);
    } else if (format_->duration > 0) {
      frames_ = std::llround(format_->duration / double(AV_TIME_BASE) * fps_);
    }
    return {};
  }

  int width() const override { return codec_->width; }
  int height() const override { return codec_->height; }
  double fps() const override { return fps_; }
  std::int64_t frame_count_estimate() const override { return frames_; }
  const char* error() const override { return error_.c_str(); }

  int next(std::uint8_t* rgb, std::ptrdiff_t stride, double* time) override {
    for (;;) {
      int code = avcodec_receive_frame(codec_, frame_);
      if (code == 0) return convert(rgb, stride, time);
      if (code == AVERROR_EOF) return 0;
      if (code != AVERROR(EAGAIN)) return fail("cannot decode a frame", code);
      if (draining_) return 0;
      code = av_read_frame(format_, packet_);
      if (code == AVERROR_EOF) {
        draining_ = true;
        code = avcodec_send_packet(codec_, nullptr);
        if (code < 0 && code != AVERROR_EOF) return fail("cannot flush the decoder", code);
        continue;
      }
      if (code < 0) return fail("cannot read the file", code);
      if (packet_->stream_index == stream_) code = avcodec_send_packet(codec_, packet_);
      av_packet_unref(packet_);
      if (code < 0 && code != AVERROR(EAGAIN)) return fail("cannot decode a packet", code);
    }
  }

 private:
  int fail(const char* what, int code) {
    error_ = std::string(what) + " (" + av_error_text(code) + ")";
    return -1;
  }

  int convert(std::uint8_t* rgb, std::ptrdiff_t stride, double* time) {
    if (frame_->width != codec_->width || frame_->height != codec_->height) {
      error_ = "the frame size changes within the stream (" + std::to_string(codec_->width) + " by " +
               std::to_string(codec_->height) + ", then " + std::to_string(frame_->width) + " by " +
               std::to_string(frame_->height) + ")";
      av_frame_unref(frame_);
      return -1;
    }
    scaler_ = sws_getCachedContext(scaler_, frame_->width, frame_->height, AVPixelFormat(frame_->format), frame_->width,
                                   frame_->height, AV_PIX_FMT_RGB24, SWS_BICUBIC | SWS_ACCURATE_RND, nullptr, nullptr,
                                   nullptr);
    if (!scaler_) {
      av_frame_unref(frame_);
      error_ = "cannot convert the frames' pixel format to RGB";
      return -1;
    }
    std::uint8_t* planes[4] = {rgb, nullptr, nullptr, nullptr};
    int strides[4] = {int(stride), 0, 0, 0};
    sws_scale(scaler_, frame_->data, frame_->linesize, 0, frame_->height, planes, strides);
    const AVStream* stream = format_->streams[stream_];
    const std::int64_t pts = frame_->best_effort_timestamp;
    if (pts != AV_NOPTS_VALUE) {
      if (first_pts_ == AV_NOPTS_VALUE) first_pts_ = pts;
      *time = (pts - first_pts_) * av_q2d(stream->time_base);
    } else {
      *time = decoded_ / fps_;
    }
    ++decoded_;
    av_frame_unref(frame_);
    return 1;
  }

  AVFormatContext* format_ = nullptr;
  AVCodecContext* codec_ = nullptr;
  AVFrame* frame_ = nullptr;
  AVPacket* packet_ = nullptr;
  SwsContext* scaler_ = nullptr;
  int stream_ = -1;
  double fps_ = 0.0;
  std::int64_t frames_ = 0, decoded_ = 0, first_pts_ = AV_NOPTS_VALUE;
  bool draining_ = false;
  std::string error_;
};

}  // namespace

extern "C" __attribute__((visibility("default"))) facesynth::video_plugin::Decoder* facesynth_video_open(
    int interface_version, const char* path, char* error, std::size_t error_size) {
  auto report = [&](const std::string& text) {
    if (error_size) {
      std::strncpy(error, text.c_str(), error_size - 1);
      error[error_size - 1] = '\0';
    }
  };
  if (interface_version != facesynth::video_plugin::kInterfaceVersion) {
    report("the video plugin speaks interface " + std::to_string(facesynth::video_plugin::kInterfaceVersion) +
           ", the caller " + std::to_string(interface_version) + " (a stale libfacesynth_video plugin)");
    return nullptr;
  }
  try {
    av_log_set_level(AV_LOG_QUIET);  // every problem is reported to the caller instead
    auto decoder = new FfmpegDecoder();
    if (std::string problem = decoder->open(path); !problem.empty()) {
      delete decoder;
      report(problem);
      return nullptr;
    }
    return decoder;
  } catch (const std::exception& failure) {
    report(failure.what());
    return nullptr;
  }
}
