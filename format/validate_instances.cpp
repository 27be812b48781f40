/// \file
/// Validation of Instances (format minor 5) and of Lights, whose InstanceTriangle kind names an
/// instance and a triangle of its Blas. The tolerances are stated in format/SPEC.md (section 9).

#include "format/validate_support.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace kiln::format {

namespace {

/// Largest relative error allowed in world_from_object * object_from_world against the identity:
/// each entry of the product may differ from the identity by this times the sum of the magnitudes
/// of the products it adds (so the bound scales with the matrices and with float rounding).
constexpr double kInverseTolerance = 1e-4;
/// A transform is singular when |det| is at most this times the product of its rows' lengths
/// (Hadamard's bound: the ratio is 1 for orthogonal rows and 0 for dependent ones).
constexpr double kSingularRatio = 1e-6;
/// Slack, relative to the coordinates' magnitude, allowed for Instance bounds against the
/// transformed Blas box (rounding of the compiler's float arithmetic).
constexpr double kBoundsTolerance = 1e-5;

/// Entry (r, k) of a 3x4 row-major affine matrix, in double.
double at(const float* m, int r, int k) { return double{m[r * 4 + k]}; }

double determinant3(const float* m) {
    return at(m, 0, 0) * (at(m, 1, 1) * at(m, 2, 2) - at(m, 1, 2) * at(m, 2, 1)) -
           at(m, 0, 1) * (at(m, 1, 0) * at(m, 2, 2) - at(m, 1, 2) * at(m, 2, 0)) +
           at(m, 0, 2) * (at(m, 1, 0) * at(m, 2, 1) - at(m, 1, 1) * at(m, 2, 0));
}

bool singular(const float* m, double det) {
    double rows = 1.0;
    for (int r = 0; r < 3; ++r) rows *= std::sqrt(at(m, r, 0) * at(m, r, 0) + at(m, r, 1) * at(m, r, 1) + at(m, r, 2) * at(m, r, 2));
    return !(std::fabs(det) > kSingularRatio * rows);
}

/// Whether a o b (a applied after b) is the identity within kInverseTolerance, the translation
/// column included; `what` receives the first entry that is not.
bool composes_to_identity(const float* a, const float* b, std::string& what) {
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 4; ++k) {
            double sum = k == 3 ? at(a, r, 3) : 0.0;
            double magnitude = std::fabs(sum);
            for (int j = 0; j < 3; ++j) {
                sum += at(a, r, j) * at(b, j, k);
                magnitude += std::fabs(at(a, r, j) * at(b, j, k));
            }
            const double expected = r == k ? 1.0 : 0.0;
            if (!(std::fabs(sum - expected) <= kInverseTolerance * magnitude)) {
                what = "entry (" + std::to_string(r) + ", " + std::to_string(k) + ") of world_from_object * "
                       "object_from_world is " + std::to_string(sum) + ", expected " + std::to_string(expected);
                return false;
            }
        }
    }
    return true;
}

/// The box of the eight corners of `b`'s bounds placed by `m`.
void transformed_box(const float* m, const Blas& b, double lo[3], double hi[3]) {
    for (int k = 0; k < 3; ++k) {
        lo[k] = at(m, k, 3);
        hi[k] = at(m, k, 3);
        for (int j = 0; j < 3; ++j) { // extent along k: each column's smaller and larger end
            const double e0 = at(m, k, j) * double{b.bounds_min[j]};
            const double e1 = at(m, k, j) * double{b.bounds_max[j]};
            lo[k] += std::min(e0, e1);
            hi[k] += std::max(e0, e1);
        }
    }
}

Status check_instance(const Checker& c, size_t i, const Instance& v, std::span<const Blas> blases,
                      size_t material_count, size_t object_count) {
    const std::string where = "Instances[" + std::to_string(i) + "]";
    if (v.blas >= blases.size()) {
        return c.fail(where, "blas " + std::to_string(v.blas) + " out of range (" + std::to_string(blases.size()) + " Blas)");
    }
    if (v.material != kNone && v.material >= material_count) {
        return c.fail(where, "material index " + std::to_string(v.material) + " out of range");
    }
    if (v.object != kNone && v.object >= object_count) return c.fail(where, "object index out of range");
    if ((v.flags & ~uint32_t{kInstanceMirrored}) != 0) return c.fail(where, "unknown flags");
    if (!finite_all(v.world_from_object, 12) || !finite_all(v.object_from_world, 12)) {
        return c.fail(where, "non-finite transform");
    }
    const double det = determinant3(v.world_from_object);
    if (singular(v.world_from_object, det)) {
        return c.fail(where, "world_from_object is not invertible (determinant " + std::to_string(det) + ")");
    }
    std::string mismatch;
    if (!composes_to_identity(v.world_from_object, v.object_from_world, mismatch)) {
        return c.fail(where, "object_from_world is not the inverse of world_from_object: " + mismatch);
    }
    if (((v.flags & kInstanceMirrored) != 0) != (det < 0.0)) {
        return c.fail(where, std::string("kInstanceMirrored ") + ((v.flags & kInstanceMirrored) != 0 ? "set" : "clear") +
                                 " but the determinant is " + std::to_string(det));
    }
    if (!finite_all(v.bounds_min, 3) || !finite_all(v.bounds_max, 3)) return c.fail(where, "non-finite bounds");
    double lo[3], hi[3];
    transformed_box(v.world_from_object, blases[v.blas], lo, hi);
    for (int k = 0; k < 3; ++k) {
        const double slack = kBoundsTolerance * (std::fabs(lo[k]) + std::fabs(hi[k]));
        if (double{v.bounds_min[k]} > lo[k] + slack || double{v.bounds_max[k]} < hi[k] - slack) {
            return c.fail(where, "bounds do not hold Blas[" + std::to_string(v.blas) + "]'s box placed by world_from_object (axis " +
                                     std::to_string(k) + ": [" + std::to_string(lo[k]) + ", " + std::to_string(hi[k]) + "])");
        }
    }
    return Status::success();
}

} // namespace

Status check_instances(const Checker& c, const SectionViews& views) {
    const auto instances = typed<Instance>(views.find(SectionKind::Instances));
    const auto blases = typed<Blas>(views.find(SectionKind::Blas));
    const size_t materials = typed<Material>(views.find(SectionKind::Materials)).size();
    const size_t objects = typed<ObjectInfo>(views.find(SectionKind::Objects)).size();
    std::vector<bool> placed(blases.size(), false);
    for (size_t i = 0; i < instances.size(); ++i) {
        KILN_TRY(check_instance(c, i, instances[i], blases, materials, objects));
        placed[instances[i].blas] = true;
    }
    // A Blas no instance places is unreachable data: the compiler never writes one, so a file that
    // holds one was not written by it.
    for (size_t b = 0; b < blases.size(); ++b) {
        if (!placed[b]) return c.fail("Blas[" + std::to_string(b) + "]", "placed by no instance");
    }
    return Status::success();
}

Status check_lights(const Checker& c, const SectionViews& views, const TreeLayout& layout) {
    const auto lights = typed<Light>(views.find(SectionKind::Lights));
    const auto instances = typed<Instance>(views.find(SectionKind::Instances));
    const auto blases = typed<Blas>(views.find(SectionKind::Blas));
    const size_t analytics = typed<AnalyticPrimitive>(views.find(SectionKind::AnalyticPrimitives)).size();
    for (size_t i = 0; i < lights.size(); ++i) {
        const Light& l = lights[i];
        const std::string where = "Lights[" + std::to_string(i) + "]";
        const uint32_t kind = l.kind & kLightKindMask;
        const uint32_t instance = l.kind >> kLightInstanceShift;
        if (kind > static_cast<uint32_t>(LightKind::InstanceTriangle)) {
            return c.fail(where, "unknown light kind " + std::to_string(kind));
        }
        if (kind != static_cast<uint32_t>(LightKind::InstanceTriangle) && instance != 0) {
            return c.fail(where, "instance bits set on a light that is not an InstanceTriangle");
        }
        if (kind == static_cast<uint32_t>(LightKind::InstanceTriangle)) {
            if (instance >= instances.size()) {
                return c.fail(where, "instance " + std::to_string(instance) + " out of range (" +
                                         std::to_string(instances.size()) + " instances)");
            }
            const Blas& b = blases[instances[instance].blas]; // check_instances checked the id
            if (l.index < b.first_triangle || l.index - b.first_triangle >= b.triangle_count) {
                return c.fail(where, "triangle " + std::to_string(l.index) + " outside the triangles [" +
                                         std::to_string(b.first_triangle) + ", " +
                                         std::to_string(uint64_t{b.first_triangle} + b.triangle_count) +
                                         ") of instance " + std::to_string(instance) + "'s Blas[" +
                                         std::to_string(instances[instance].blas) + "]");
            }
        } else {
            const bool triangle = kind == static_cast<uint32_t>(LightKind::Triangle);
            const uint64_t limit = triangle ? layout.world_triangles : analytics;
            if (l.index >= limit) {
                return c.fail(where, "primitive index " + std::to_string(l.index) + " out of range (" +
                                         std::to_string(limit) + (triangle ? " world triangles)" : " analytic primitives)"));
            }
        }
        if (!std::isfinite(l.power) || l.power < 0.0f || !std::isfinite(l.area) || l.area < 0.0f) {
            return c.fail(where, "bad power or area");
        }
    }
    return Status::success();
}

} // namespace kiln::format
