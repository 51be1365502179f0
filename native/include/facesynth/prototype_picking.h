// Prototype stills picked out of a video of the face itself (facesynth prototypes): a rig from a clip
// instead of a curated set of photos.
//
// Candidates are tracked frames (confidence at least 0.5) that are
//   - sharp: the variance of the Laplacian over the face's box at least 0.7 of the clip's median (motion blur
//     and lost focus lower it);
//   - not mid-blink: each eye's aspect ratio (Soukupová and Čech, 2016: the eyelids' two gaps over the eye's
//     width) at least 0.75 of the clip's median;
//   - not turned: head_turn_degrees within kLargeHeadTurnDegrees of the neutral's (analyze's warning).
// The neutral, unless given: among the candidates with the mouth closed (inner-lip gap under 0.05 eye
// distances), the one nearest the clip's median shape (retargeting.h median_shape_frame's measure). Then the
// other K - 1 by farthest-point sampling of the candidates' shapes (each taken onto the neutral's by a
// similarity, in eye distances): each pick is the candidate farthest, in RMS point distance, from every
// frame picked so far. A candidate within 0.015 eye distances of a picked frame (about tracking noise; the
// expressions of a talking clip reach 0.05) is a near-duplicate and is
// never picked, so a clip with little variety gives fewer than K.
#pragma once

#include <facesynth/face_track.h>
#include <facesynth/landmark_detector.h>
#include <facesynth/option_table.h>
#include <facesynth/progress.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facesynth {

struct PrototypePickOptions {
  int count = 12;                    // K: the neutral and K - 1 expressions (range: the table)
  std::optional<int> neutral_frame;  // default: as above
};

// The table of PrototypePickOptions (option_table.h): count. The CLI's prototypes flag, pick_prototypes()'s
// keyword, the stub and the add-on's Prototypes are made from it.
const OptionTable<PrototypePickOptions>& prototype_pick_option_fields();

// What each frame was measured at, beside its track: the sharpness (variance of the Laplacian over the
// face's box; 0 where the face was lost).
struct FrameMeasures {
  std::vector<double> sharpness;  // one per track frame
};

// The chosen frames' numbers, the neutral first, then in the order farthest-point sampling picked them.
// `track` (raw fits are best: smoothing lags) and `measures` of the same frames. InvalidArgument when the
// given neutral frame is not a tracked frame of the track, or fewer than 2 candidates remain (the message
// says how many frames each rule left out).
std::vector<int> pick_prototype_frames(const FaceTrack& track, const FrameMeasures& measures,
                                       const PrototypePickOptions& options);

struct PickedPrototypes {
  std::vector<int> frames;  // as pick_prototype_frames gives them
  std::string neutral;      // its still's stem: frame_NNNNN
  std::filesystem::path folder;
};

// Tracks `video` (unless `track` is given: then only its sharpness is measured, one decoding pass), picks
// the frames, and writes them into `folder` (created): frame_NNNNN.png (the decoded frame, 8-bit), its .pts
// (the frame's points) and prototypes.json naming the neutral, last, so a folder with prototypes.json is
// complete. The folder is a prototype set `analyze` and the add-on's Set up take as it is. FileError naming
// the video (or the track) on any problem before anything is written.
PickedPrototypes pick_prototypes(const std::filesystem::path& video, const std::filesystem::path& folder,
                                 const LandmarkDetector& detector, const PrototypePickOptions& options = {},
                                 const std::optional<FaceTrack>& track = std::nullopt,
                                 const ProgressCallback& progress = {});

}  // namespace facesynth
