// The albedo AOV is what denoisers take (runtime/core/integrator.h denoiser_albedo): in [0, 1] for
// every material, an emitter's colour normalised to its largest channel, base colours clamped.

#include "runtime/core/integrator.h"
#include "tests/runtime/core/material_test_support.h"

#include <gtest/gtest.h>

namespace kiln {
namespace {

using format::MaterialType;

void expect_vec3(Vec3 got, Vec3 want) {
    EXPECT_FLOAT_EQ(got.x, want.x);
    EXPECT_FLOAT_EQ(got.y, want.y);
    EXPECT_FLOAT_EQ(got.z, want.z);
}

TEST(AovAlbedo, WhiteLightOfEmittance5ReadsOne) {
    format::Material light = test::make_material(MaterialType::Emitting, {1.0f, 1.0f, 1.0f});
    light.emission[0] = light.emission[1] = light.emission[2] = 5.0f; // RGB 1 * EMITTANCE 5
    expect_vec3(denoiser_albedo(light), {1.0f, 1.0f, 1.0f});
}

TEST(AovAlbedo, ColouredLightKeepsItsHue) {
    format::Material light = test::make_material(MaterialType::Emitting, {1.0f, 1.0f, 1.0f});
    light.emission[0] = 8.0f;
    light.emission[1] = 4.0f;
    light.emission[2] = 0.0f;
    expect_vec3(denoiser_albedo(light), {1.0f, 0.5f, 0.0f});
}

TEST(AovAlbedo, BlackEmitterIsZero) {
    const format::Material dark = test::make_material(MaterialType::Emitting, {1.0f, 1.0f, 1.0f});
    expect_vec3(denoiser_albedo(dark), {0.0f, 0.0f, 0.0f});
}

TEST(AovAlbedo, SurfacesGiveTheirBaseColourClampedToUnitRange) {
    for (const MaterialType t :
         {MaterialType::Diffuse, MaterialType::Specular, MaterialType::Transmissive,
          MaterialType::Dielectric, MaterialType::Pbr}) {
        expect_vec3(denoiser_albedo(test::make_material(t, {0.25f, 0.5f, 0.75f})),
                    {0.25f, 0.5f, 0.75f});
        expect_vec3(denoiser_albedo(test::make_material(t, {1.7f, -0.2f, 1.0f})),
                    {1.0f, 0.0f, 1.0f});
    }
}

} // namespace
} // namespace kiln
