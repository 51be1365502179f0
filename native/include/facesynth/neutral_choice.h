// The neutral of a prototype set that names none (no prototypes.json "neutral", no --neutral): the photo every
// other one is aligned to, whose face a performance's rest lands on. The first file in sorted order was taken
// silently before; a stock set whose first photo is scrunched then gave a rig that never opened its eyes.
//
// A face can be the neutral when (68 layout) its mouth is closed (inner_lip_gap under 0.05 eye distances), both
// eyes are open (eye_opening at least 0.75 of the set's median) and it faces the camera as the set does
// (head_turn_degrees within kLargeHeadTurnDegrees of the set's median). The first file in sorted order is kept
// when it can be (the sample stills' franck_01829: no frame changes for sets that were right); otherwise the
// face that can be, nearest the set's median shape (retargeting.h median_shape_frame's measure: head motion
// removed). With none that can be, the rules relax in turn (the turn, then the mouth, then the eyes), and the
// reason says which. Other layouts: the first file (nothing to measure by).
#pragma once

#include <facesynth/points.h>

#include <string>
#include <vector>

namespace facesynth {

struct NeutralChoice {
  std::size_t index = 0;
  std::string reason;  // one line for the CLI, the module and the add-on's panel
};

// faces: each prototype's points (N by 2, the same N), in sorted order; names: their file stems.
// InvalidArgument for an empty set or names of another count.
NeutralChoice choose_neutral(const std::vector<Points>& faces, const std::vector<std::string>& names);

// Why face `neutral` is a set's neutral (a model's, after the fact): choose_neutral's reason when it chooses
// that face, else that it was named (prototypes.json or --neutral).
std::string neutral_reason(const std::vector<Points>& faces, const std::vector<std::string>& names,
                           std::size_t neutral);

}  // namespace facesynth
