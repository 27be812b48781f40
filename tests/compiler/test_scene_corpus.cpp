// A corpus of small scenes written in the styles of CIS 565 students' scenes (2024-25) and the
// course base code (tests/data/scenes/corpus): each must compile, and read as its author meant
// (material types and values, object counts and placement), not merely compile.

#include "compiler/compile.h"
#include "compiler/scene_json.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

namespace {

using kiln::compiler::SceneIR;
using kiln::format::MaterialType;
namespace fs = std::filesystem;

fs::path corpus_dir() { return kiln::test::source_dir() / "tests" / "data" / "scenes" / "corpus"; }

struct CorpusScene {
    const char* file;
    std::map<std::string, MaterialType> materials; ///< course materials by name
    size_t analytics;
    size_t triangles;
    std::vector<const char*> warnings; ///< each must appear in some warning
};

class Corpus : public ::testing::TestWithParam<CorpusScene> {};

const kiln::format::Material* material_named(const SceneIR& ir, const std::string& name) {
    for (const auto& m : ir.materials)
        if (m.name == name) return &m.material;
    return nullptr;
}

TEST_P(Corpus, ReadsAsMeantAndCompiles) {
    const CorpusScene& c = GetParam();
    const fs::path scene = corpus_dir() / c.file;
    SceneIR ir;
    const kiln::Status s = kiln::compiler::load_scene_json(scene.string(), ir);
    ASSERT_TRUE(s.ok()) << s.message();
    for (const auto& [name, type] : c.materials) {
        const kiln::format::Material* m = material_named(ir, name);
        ASSERT_NE(m, nullptr) << name;
        EXPECT_EQ(m->type, static_cast<uint32_t>(type)) << name;
    }
    EXPECT_EQ(ir.analytics.size(), c.analytics);
    EXPECT_EQ(ir.triangle_positions.size(), c.triangles);
    for (const char* w : c.warnings) {
        bool found = false;
        for (const std::string& line : ir.warnings) found = found || line.find(w) != std::string::npos;
        EXPECT_TRUE(found) << "no warning with \"" << w << "\"";
    }

    kiln::compiler::CompileOptions options;
    options.input = scene.string();
    options.output = (kiln::test::temp_dir(std::string("corpus-") + c.file) / "out.kiln").string();
    options.threads = 1;
    kiln::compiler::CompileReport report;
    const kiln::Status compiled = kiln::compiler::compile_scene(options, report);
    ASSERT_TRUE(compiled.ok()) << compiled.message();
    EXPECT_TRUE(fs::is_regular_file(options.output));
}

INSTANTIATE_TEST_SUITE_P(
    SceneCorpus, Corpus,
    ::testing::Values(
        CorpusScene{"base_cornell.json",
                    {{"light", MaterialType::Emitting}, {"diffuse_white", MaterialType::Diffuse},
                     {"specular_white", MaterialType::Specular}},
                    3, 0, {}},
        CorpusScene{"glass_styles.json",
                    {{"glass", MaterialType::Dielectric}, {"water", MaterialType::Dielectric},
                     {"clear", MaterialType::Dielectric}, {"flagged", MaterialType::Dielectric},
                     {"spec_only", MaterialType::Dielectric}},
                    6, 0, {"TYPE \"Glass\" read as Dielectric", "IOR 1.5 from \"ETA\"", "HAS_REFRACTIVE 1"}},
        CorpusScene{"microfacet_styles.json",
                    {{"plastic", MaterialType::Pbr}, {"brushed", MaterialType::Pbr}, {"steel", MaterialType::Pbr},
                     {"copper", MaterialType::Pbr}, {"disney", MaterialType::Pbr}, {"mirror", MaterialType::Specular}},
                    7, 0, {"TYPE \"Conductor\" read as Pbr", "from \"ALPHA\""}},
        CorpusScene{"albedo_upper_case.json",
                    {{"lamp", MaterialType::Emitting}, {"white", MaterialType::Diffuse},
                     {"chrome", MaterialType::Specular}, {"amber", MaterialType::Transmissive}},
                    3, 4, {"TYPE \"LIGHT\" read as Emitting", "\"FILENAME\" read as the mesh file"}},
        CorpusScene{"mesh_keys.json", {{"white", MaterialType::Diffuse}}, 1, 16,
                    {"extension added", "path component(s)", "another letter case"}},
        CorpusScene{"squares_and_gltf.json", {{"light", MaterialType::Emitting}}, 0, 3 * 2 + 4,
                    {"list of one"}}),
    [](const auto& test_info) { return kiln::test::param_name(test_info.param.file); });

/// The rect light of squares_and_gltf.json (rubenaryo's cornell.json placement): ROTAT x 90 turns
/// the xy square into the ceiling at y = 9.9, 3 x 3, facing down.
TEST(SceneCorpus, RectCeilingLightIsWhereTheCourseConventionPutsIt) {
    SceneIR ir;
    ASSERT_TRUE(kiln::compiler::load_scene_json((corpus_dir() / "squares_and_gltf.json").string(), ir).ok());
    ASSERT_GE(ir.triangle_positions.size(), 2u);
    float lo[3] = {1e9f, 1e9f, 1e9f}, hi[3] = {-1e9f, -1e9f, -1e9f};
    for (size_t t = 0; t < 2; ++t)
        for (const float* v : {ir.triangle_positions[t].p0, ir.triangle_positions[t].p1, ir.triangle_positions[t].p2})
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], v[k]);
                hi[k] = std::max(hi[k], v[k]);
            }
    EXPECT_NEAR(lo[0], -1.5f, 1e-4f);
    EXPECT_NEAR(hi[0], 1.5f, 1e-4f);
    EXPECT_NEAR(lo[1], 9.9f, 1e-4f);
    EXPECT_NEAR(hi[1], 9.9f, 1e-4f);
    EXPECT_NEAR(lo[2], -1.5f, 1e-4f);
    EXPECT_NEAR(hi[2], 1.5f, 1e-4f);
    EXPECT_NEAR(ir.triangle_attributes[0].n0[1], -1.0f, 1e-5f);
    EXPECT_GT(ir.materials[ir.triangle_attributes[0].material].material.emission[0], 0.0f);
}

} // namespace
