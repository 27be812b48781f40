#pragma once
/// \file
/// Compile-time environment maps: reading equirectangular HDR images (.hdr, .exr and whatever else
/// OpenImageIO reads as float RGB), the ROTATION of the scene file, and baking a map into its
/// EnvironmentData bytes: an RGB float mip chain (for the camera-ray background) and the
/// piecewise-constant 2D sampling distribution with the sin(theta) factor (marginal and
/// conditional CDFs). Layout and conventions: format/SPEC.md ("Environments").

#include "compiler/scene_ir.h"
#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

/// Reads `path` into `out` (level 0 texels, name = file stem, source_file = path). Grey images are
/// replicated to RGB, extra channels dropped; negative and non-finite texels become 0 (with a
/// warning appended to `warnings` when there are any).
Status load_environment_image(const std::string& path, EnvironmentIR& out, std::vector<std::string>* warnings = nullptr);

/// The rotation of ROTATION [x, y, z] degrees as a 3x3 row-major matrix, Rx * Ry * Rz (the order
/// of the objects' ROTAT); a single number is a rotation about +y.
void environment_rotation(float x_degrees, float y_degrees, float z_degrees, float out[9]);

/// One baked map: the EnvironmentMap record with offsets relative to `bytes`.
struct BakedEnvironment {
    format::EnvironmentMap map{}; ///< string ids and select_probability are filled in by the emitter
    std::vector<uint8_t> bytes;   ///< mip levels, then the marginal CDF, then the conditional CDFs
};

/// Builds the mip chain (each level the area average of the one above) and the sampling tables of
/// `env`. Texel weights are luminance * sin(theta of the row centre); a map whose weights are all
/// zero gets uniform tables.
Status bake_environment(const EnvironmentIR& env, BakedEnvironment& out);

/// Builds a CDF of `weights.size() + 1` floats from non-negative weights: starts at 0, never
/// decreases, ends at exactly 1 (uniform when the weights sum to 0). Returns the weight sum.
double build_cdf(const std::vector<double>& weights, float* cdf);

} // namespace kiln::compiler
