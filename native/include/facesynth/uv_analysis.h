// The offline analysis for prototypes already in correspondence: maps in one mesh's UV space (the paper's
// §6 extension to 3-D surfaces). Against `analyze` (model.h), for photos:
//   - no alignment, colour equalisation or post-warp: a texel is the same point of the surface in every map;
//   - motion correlation (eq. 1) on the texels' offsets from the neutral's map (3-D vectors, or heights),
//     averaged over the covered texels of each grid cell; graph nodes are the cells with any covered texel;
//     no mirror images (a UV layout has no known symmetry);
//   - region weights (eq. 10) from the feature vertices' 3-D positions (N by 3, the mesh's local frame; the
//     mesh frame has no head motion to remove); the regions' controlling points from the feature vertices'
//     texel positions;
//   - before decomposition every map's uncovered texels (between and around UV islands) are filled by
//     push-pull (uv_maps.h), so no island border enters a band as a step; after segmentation the uncovered
//     cells join their nearest region (4-neighbour growth), so the gutter is synthesized with the weights of
//     the island beside it and texture filtering across an island border reads a continuation, not a seam.
//     The coverage mask is the model's face_mask: which texels are real;
//   - the set's seams (uv_seams) are kept in the model: each synthesized map is stitched along them
//     (SeamStitcher), since the two sides of a seam lie apart in the map and each is synthesized with its
//     own region's weights and tiles, while on the mesh they are one line;
//   - a 3-channel map is a vector: its components keep their own layers, and the σ statistics of eq. 11-12
//     are those of the vector's length (√ Σ_c σ_c²), so one choice of prototype carries all three.
#pragma once

#include <facesynth/model.h>
#include <facesynth/progress.h>
#include <facesynth/uv_prototype_set.h>

namespace facesynth {

// Builds a ModelKind::uv_map model from a validated set (validate_uv_prototype_set; InvalidArgument
// otherwise, or when the maps do not move anywhere). options.alignment and mirror_for_segmentation are not
// used. Progress stages: "decompose NAME (i/m)", "segment", "done".
Model analyze_uv_maps(const UvPrototypeSet& set, const AnalysisOptions& options = {},
                      const ProgressCallback& progress = {});

}  // namespace facesynth
