#include <facesynth/arkit_basis.h>
#include <facesynth/arkit_performance.h>
#include <facesynth/errors.h>
#include <facesynth/uv_analysis.h>

#include <gtest/gtest.h>

#include <memory>

#include "procedural_surface.h"

namespace facesynth {
namespace {

using testing::procedural_set;

// A mesh rig's model whose expressions are named as Faceit or FaceBuilder name shape keys: two ARKit shapes
// (one in PascalCase with _L) and one that is not.
const Model& arkit_named_uv_model() {
  static const Model model = [] {
    AnalysisOptions options;
    options.segmentation.grid = 16;
    return analyze_uv_maps(procedural_set({{"neutral", {}},
                                           {"JawOpen", {{0.27, 0.5, 1.0, 2.6}}},
                                           {"eyeBlink_L", {{0.73, 0.5, 0.6, 1.3}}},
                                           {"smirk", {{0.5, 0.3, 0.8, 0.4}}}},
                                          64),
                           options);
  }();
  return model;
}

const Eigen::MatrixXd& positions_of(const Model& model, const std::string& name) {
  for (const ModelPrototype& p : model.prototypes)
    if (p.name == name) return p.positions;
  throw std::runtime_error("no prototype " + name);
}

TEST(ArkitTakePositions, MoveTheFeatureVerticesByTheArkitNamedExpressionsAlone) {
  const Model& model = arkit_named_uv_model();
  ArkitTake take;
  take.rows.resize(3);
  take.rows[1].weights(arkit_shape_index("jawOpen")) = 0.5;
  take.rows[2].weights(arkit_shape_index("jawOpen")) = 1.0;
  take.rows[2].weights(arkit_shape_index("eyeBlinkLeft")) = 0.25;
  take.rows[2].weights(arkit_shape_index("mouthSmileLeft")) = 1.0;  // no such expression: nothing moves for it
  take.rows[2].head << 0.3, 0.1, 0.0;                                // a mesh rig has no head to turn
  const std::vector<Eigen::MatrixXd> positions = arkit_take_positions(take, model);
  ASSERT_EQ(positions.size(), 3u);
  const Eigen::MatrixXd& neutral = positions_of(model, "neutral");
  const Eigen::MatrixXd jaw = positions_of(model, "JawOpen") - neutral, blink = positions_of(model, "eyeBlink_L") - neutral;
  ASSERT_GT(jaw.norm(), 1e-3);
  EXPECT_LT((positions[0] - neutral).norm(), 1e-12);
  EXPECT_LT((positions[1] - (neutral + 0.5 * jaw)).norm(), 1e-12);
  EXPECT_LT((positions[2] - (neutral + jaw + 0.25 * blink)).norm(), 1e-12);
  const std::vector<std::pair<int, int>> named = arkit_named_prototypes(model);
  ASSERT_EQ(named.size(), 2u);  // smirk is not an ARKit shape
  EXPECT_EQ(named[0].second, arkit_shape_index("jawOpen"));
}

TEST(ArkitTakePositions, RefuseARigWithoutArkitExpressionsNamingThem) {
  AnalysisOptions options;
  options.segmentation.grid = 16;
  const Model plain = analyze_uv_maps(
      procedural_set({{"neutral", {}}, {"left", {{0.27, 0.5, 1.0, 2.6}}}, {"right", {{0.73, 0.5, 0.6, 1.3}}}}, 64),
      options);
  ArkitTake take;
  take.rows.resize(1);
  try {
    arkit_take_positions(take, plain);
    ADD_FAILURE() << "a rig of no ARKit shape was driven";
  } catch (const InvalidArgument& problem) {
    EXPECT_NE(std::string(problem.what()).find("none of the model's expressions is named after an ARKit shape "
                                               "(neutral, left, right)"),
              std::string::npos)
        << problem.what();
  }
  EXPECT_THROW(arkit_take_positions(ArkitTake{}, arkit_named_uv_model()), InvalidArgument);  // no rows
}

}  // namespace
}  // namespace facesynth
