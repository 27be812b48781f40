#pragma once
/// \file
/// Compile-time light sampling tables: the power-proportional alias table over the Lights section
/// (Vose, "A Linear Algorithm for Generating Random Numbers with a Given Distribution", IEEE TSE
/// 1991) and the odds with which next-event estimation samples an environment map instead of a
/// light.

#include "format/kiln_format.h"

#include <span>
#include <vector>

namespace kiln::compiler {

/// The alias table of `weights` (non-negative; uniform when they sum to 0): entry i keeps i with
/// probability `threshold`, otherwise takes `alias`; `pmf` is weight i / total.
std::vector<format::LightAlias> build_alias_table(std::span<const float> weights);

/// The probability of sampling an environment whose integrated luminance is `luminance_integral`
/// rather than one of the lights (total power `light_power`) in a scene of world bounds
/// [lo, hi]: the environment's power is that integral times the cross-section pi r^2 of the
/// bounding sphere, and the odds are power-proportional, kept in [0.1, 0.9] so neither strategy
/// starves. 1 without lights, 0 for a black map with lights.
float environment_select_probability(float luminance_integral, float light_power, const float lo[3], const float hi[3]);

} // namespace kiln::compiler
