// The feature-based warp (paper §3.1): the one warp that aligns prototypes to the neutral face and
// post-warps synthesised faces to new feature points. A thin-plate spline from target to source points
// (thin_plate_spline.h), its backward map on a coarse grid and its exact inverse (warp_map.h), and one
// Lanczos-4 resampling through the map (lanczos_remap.h). Which point pairs a face's warp uses (the
// feature points, the virtual forehead, the frame pinned to the head pose, close pairs merged) is
// alignment's (alignment.h).
#pragma once

#include <facesynth/lanczos_remap.h>
#include <facesynth/thin_plate_spline.h>
#include <facesynth/warp_map.h>
