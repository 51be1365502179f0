#include <facesynth/errors.h>
#include <facesynth/face_layout.h>
#include <facesynth/neutral_choice.h>
#include <facesynth/prototype_set.h>
#include <facesynth/retargeting.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace facesynth {
namespace {

double median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

struct Measures {
  bool mouth_closed, eyes_open, facing;
  double turn;  // from the set's median, degrees
};

// What keeps face i from being the neutral, in words ("" when nothing).
std::string problem_of(const Measures& m) {
  std::vector<std::string> problems;
  if (!m.eyes_open) problems.push_back("its eyes half shut");
  if (!m.mouth_closed) problems.push_back("its mouth open");
  if (!m.facing) {
    char turn[64];
    std::snprintf(turn, sizeof turn, "its head turned %.0f° from the others'", m.turn);
    problems.push_back(turn);
  }
  std::string text;
  for (std::size_t i = 0; i < problems.size(); ++i) text += (i ? i + 1 == problems.size() ? " and " : ", " : "") + problems[i];
  return text;
}

}  // namespace

NeutralChoice choose_neutral(const std::vector<Points>& faces, const std::vector<std::string>& names) {
  if (faces.empty()) throw InvalidArgument("choose_neutral: no faces");
  if (names.size() != faces.size()) throw InvalidArgument("choose_neutral: one name per face is needed");
  if (faces.front().rows() != kDlibPointCount)
    return {0, names.front() + ": the first in sorted order (" + std::to_string(faces.front().rows()) +
                   " points, not dlib's 68: nothing to choose by)"};
  std::vector<double> openings, turns;
  for (const Points& face : faces) openings.push_back(eye_opening(face)), turns.push_back(head_turn_degrees(face));
  const double open = kOpenEyesFraction * median(openings), typical_turn = median(turns);
  std::vector<Measures> measures;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const double turn = turns[i] - typical_turn;
    measures.push_back({inner_lip_gap(faces[i]) < kClosedMouthGap, openings[i] >= open,
                        std::abs(turn) <= kLargeHeadTurnDegrees, turn});
  }
  const std::string first_problem = problem_of(measures.front());
  if (first_problem.empty())
    return {0, names.front() + ": the first in sorted order, its mouth closed and both eyes open"};

  // The rules a face must meet, relaxed in turn when no face meets them.
  struct Rule {
    bool eyes, mouth, facing;
    const char* says;
  };
  const Rule rules[] = {{true, true, true, "among the faces with the mouth closed and both eyes open"},
                        {true, true, false, "among the faces with the mouth closed and both eyes open (none faces "
                                            "the camera as the others do)"},
                        {true, false, false, "among the faces with both eyes open (none closes the mouth)"},
                        {false, false, false, "(no face closes the mouth with both eyes open)"}};
  const std::vector<double> distances = distances_from_median_shape(faces);
  for (const Rule& rule : rules) {
    std::size_t best = faces.size();
    double best_distance = INFINITY;
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const Measures& m = measures[i];
      if ((rule.eyes && !m.eyes_open) || (rule.mouth && !m.mouth_closed) || (rule.facing && !m.facing)) continue;
      if (distances[i] < best_distance) best_distance = distances[i], best = i;
    }
    if (best == faces.size()) continue;
    return {best, names[best] + ": nearest the set's median shape " + rule.says + " (the first in sorted order, " +
                      names.front() + ", has " + first_problem + ")"};
  }
  return {0, names.front()};  // unreachable: the last rule admits every face
}

std::string neutral_reason(const std::vector<Points>& faces, const std::vector<std::string>& names,
                           std::size_t neutral) {
  const NeutralChoice choice = choose_neutral(faces, names);
  if (choice.index == neutral) return choice.reason;
  return names.at(neutral) + ": named in prototypes.json or by --neutral";
}

}  // namespace facesynth
