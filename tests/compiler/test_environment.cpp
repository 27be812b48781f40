// Compile-time environment maps and light tables: a scene's EnvironmentMap and `--env` maps are
// baked into valid sections (default flag, names, odds), the light alias table is written and
// sorted, and validate_environment_sections rejects broken tables.

#include "compiler/compile.h"
#include "compiler/environment_import.h"
#include "format/reader.h"
#include "format/validate.h"
#include "tests/runtime/env_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

namespace kiln::test {
namespace {

std::filesystem::path write_scene(const std::filesystem::path& dir, const std::string& objects) {
    std::vector<float> texels(8 * 4 * 3);
    for (size_t i = 0; i < texels.size(); ++i) texels[i] = 0.5f + 0.4f * float(i % 7) / 7.0f;
    write_hdr(dir / "sky.hdr", 8, 4, texels);
    write_hdr(dir / "other.hdr", 4, 2, std::vector<float>(4 * 2 * 3, 1.0f));
    std::ofstream(dir / "s.json") << R"({"Materials": {"w": {"TYPE": "Diffuse", "RGB": [0.5, 0.5, 0.5]},
        "l": {"TYPE": "Emitting", "RGB": [1, 1, 1], "EMITTANCE": 3}},
      "Camera": {"RES": [8, 8], "FOVY": 30, "ITERATIONS": 1, "DEPTH": 2, "FILE": "s", "EYE": [0, 0, 5],
                 "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
      "Objects": [)" + objects + R"(],
      "EnvironmentMap": {"FILE": "sky.hdr", "INTENSITY": 2.0, "ROTATION": [0, 45, 0]}})";
    return dir / "s.json";
}

TEST(CompileEnvironment, SceneMapAndExtraMapsAreBaked) {
    const auto dir = temp_dir("compile-env");
    compiler::CompileOptions o;
    o.input = write_scene(dir, R"({"TYPE": "sphere", "MATERIAL": "w", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]})").string();
    o.output = (dir / "s.kiln").string();
    o.environments = {(dir / "other.hdr").string()};
    compiler::CompileReport report;
    const Status s = compiler::compile_scene(o, report);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(report.environments, 2u);
    format::KilnFile file;
    ASSERT_TRUE(format::KilnFile::open(o.output, file).ok());
    const auto envs = file.section<format::EnvironmentMap>(format::SectionKind::Environments);
    ASSERT_EQ(envs.size(), 2u);
    EXPECT_NE(envs[0].flags & format::kEnvironmentDefault, 0u);
    EXPECT_EQ(envs[1].flags & format::kEnvironmentDefault, 0u);
    EXPECT_STREQ(file.string(envs[0].name), "sky");
    EXPECT_STREQ(file.string(envs[1].name), "other");
    EXPECT_EQ(envs[0].width, 8u);
    EXPECT_EQ(envs[0].mip_count, 4u);
    EXPECT_FLOAT_EQ(envs[0].intensity, 2.0f);
    EXPECT_NEAR(envs[0].world_from_env[2], std::sin(3.14159265f / 4.0f), 1e-6f); // Ry(45)
    EXPECT_FLOAT_EQ(envs[0].select_probability, 1.0f) << "no lights: always the map";
    // The Environments section is required (a reader without it would render a black sky).
    EXPECT_NE(file.find(format::SectionKind::Environments)->flags & format::kSectionRequired, 0u);
}

TEST(CompileEnvironment, LightTableIsParallelSortedAndPowerProportional) {
    const auto dir = temp_dir("compile-lights");
    compiler::CompileOptions o;
    o.input = write_scene(dir, R"({"TYPE": "sphere", "MATERIAL": "l", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]},
        {"TYPE": "cube", "MATERIAL": "l", "TRANS": [3, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [2, 2, 2]},
        {"TYPE": "cube", "MATERIAL": "w", "TRANS": [-3, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]})").string();
    o.output = (dir / "s.kiln").string();
    compiler::CompileReport report;
    ASSERT_TRUE(compiler::compile_scene(o, report).ok());
    format::KilnFile file;
    ASSERT_TRUE(format::KilnFile::open(o.output, file).ok());
    const auto lights = file.section<format::Light>(format::SectionKind::Lights);
    const auto table = file.section<format::LightAlias>(format::SectionKind::LightSampling);
    ASSERT_EQ(lights.size(), 2u);
    ASSERT_EQ(table.size(), 2u);
    const double total = double(lights[0].power) + double(lights[1].power);
    for (size_t i = 0; i < 2; ++i) EXPECT_NEAR(double(table[i].pmf), double(lights[i].power) / total, 1e-6);
    const auto envs = file.section<format::EnvironmentMap>(format::SectionKind::Environments);
    ASSERT_EQ(envs.size(), 1u);
    EXPECT_GE(envs[0].select_probability, 0.1f);
    EXPECT_LE(envs[0].select_probability, 0.9f);
}

TEST(CompileEnvironment, ValidationRejectsBrokenTables) {
    compiler::EnvironmentIR ir;
    ir.width = 4;
    ir.height = 2;
    ir.texels.assign(4 * 2 * 3, 1.0f);
    compiler::BakedEnvironment baked;
    ASSERT_TRUE(compiler::bake_environment(ir, baked).ok());
    const std::vector<uint8_t> strings = {0};
    auto check = [&](const format::EnvironmentMap& map, const std::vector<uint8_t>& data) {
        std::vector<format::SectionEntry> table(3);
        table[0].kind = uint32_t(format::SectionKind::Environments);
        table[1].kind = uint32_t(format::SectionKind::EnvironmentData);
        table[2].kind = uint32_t(format::SectionKind::StringTable);
        format::SectionViews views;
        views.table = table;
        views.bytes = {{reinterpret_cast<const uint8_t*>(&map), sizeof(map)}, data, strings};
        return format::validate_environment_sections(views, "t");
    };
    format::EnvironmentMap good = baked.map;
    good.name = good.source_file = 0;
    ASSERT_TRUE(check(good, baked.bytes).ok()) << check(good, baked.bytes).message();
    {
        format::EnvironmentMap m = good;
        m.conditional_offset = baked.bytes.size(); // past the end
        EXPECT_FALSE(check(m, baked.bytes).ok());
    }
    {
        std::vector<uint8_t> d = baked.bytes;
        const float bad = 0.75f; // the marginal CDF must end at exactly 1
        std::memcpy(d.data() + good.marginal_offset + 2 * sizeof(float), &bad, sizeof(bad));
        const Status s = check(good, d);
        EXPECT_FALSE(s.ok());
        EXPECT_NE(s.message().find("marginal"), std::string::npos) << s.message();
    }
    {
        std::vector<uint8_t> d = baked.bytes;
        const float v = 0.9f, w = 0.2f; // decreasing conditional CDF
        std::memcpy(d.data() + good.conditional_offset + 1 * sizeof(float), &v, sizeof(v));
        std::memcpy(d.data() + good.conditional_offset + 2 * sizeof(float), &w, sizeof(w));
        EXPECT_FALSE(check(good, d).ok());
    }
    {
        format::EnvironmentMap m = good;
        m.world_from_env[0] = 2.0f; // not a rotation
        EXPECT_FALSE(check(m, baked.bytes).ok());
    }
    {
        format::EnvironmentMap m = good;
        m.mip_count = 9; // longer than the full chain of 4 x 2
        EXPECT_FALSE(check(m, baked.bytes).ok());
    }
}

} // namespace
} // namespace kiln::test
