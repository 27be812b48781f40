#pragma once
/// \file
/// The SBVH builder (internal to the compiler; used by bvh_builder.cpp): Stich, Friedrich and
/// Dietrich, "Spatial Splits in Bounding Volume Hierarchies" (HPG 2009). Object splits by binned
/// SAH (exact sweep for small nodes), spatial splits by binning clipped triangle references along
/// each axis, tried where the object split's children overlap by more than alpha of the root's
/// area, with reference unsplitting; a duplication budget bounds the growth.

#include "compiler/bvh_build_types.h"
#include "format/kiln_format.h"

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace kiln::compiler::bvh {

struct SbvhParams {
    uint32_t bins = 16;        ///< object and spatial bins per axis
    uint32_t leaf_size = 4;    ///< hard cap on references per leaf
    float ct = 1.0f;           ///< SAH C_t
    float ci = 1.0f;           ///< SAH C_i
    float alpha = 1e-5f;       ///< overlap threshold, fraction of the root's surface area
    float max_duplication = 0.5f; ///< extra references allowed per input reference
    uint32_t threads = 1;      ///< unused: the build is serial (deterministic by construction)
};

/// Builds over `refs` (one per primitive; triangle ids index `triangles`). Returns the nodes;
/// `leaf_refs` receives every leaf's references in depth-first leaf order, with clipped bounds;
/// a triangle id appears once per leaf that references it.
std::unique_ptr<NodeArena> build_sbvh(std::span<const format::TrianglePositions> triangles,
                                      std::span<const PrimRef> refs, const SbvhParams& params,
                                      std::vector<PrimRef>& leaf_refs);

} // namespace kiln::compiler::bvh
