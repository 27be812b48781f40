#pragma once
/// \file
/// Emits the GPU trace layout of the binary BVH (format::TraceNode[], section TraceBvhNodes): one
/// 64-byte node per interior BvhNode holding both children's boxes (Aila and Laine 2009), same
/// depth-first order, same leaves. format/SPEC.md ("TraceNode") and docs/bvh.md.

#include "format/kiln_format.h"

#include <span>
#include <vector>

namespace kiln::compiler {

/// The trace nodes of `binary` (node 0 the root, node 1 padding, children at `first`, `first + 1`,
/// as build_bvh emits; a valid tree). A single-leaf tree gives one node: the leaf and an empty child.
std::vector<format::TraceNode> build_trace_nodes(std::span<const format::BvhNode> binary);

} // namespace kiln::compiler
