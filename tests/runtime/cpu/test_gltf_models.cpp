/// Every glTF model in ../shared/assets (gltf/ and meshes/tinybvh-gltf/) compiles inside a small
/// scene (camera, floor, emitting panel) and renders a few samples on the CPU without NaN or Inf,
/// with both integrators; a model whose required extension Kiln does not support fails with a
/// message naming the extension instead.

#include "runtime/cpu/cpu_renderer.h"
#include "tests/runtime/cpu/render_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace kiln {
namespace {

namespace fs = std::filesystem;

/// The model files: <dir>/<name>.gltf|.glb, or <dir>/glTF-Binary/<name>.glb, or the first .gltf/.glb.
std::vector<fs::path> model_files(const fs::path& root) {
    std::vector<fs::path> out;
    if (!fs::is_directory(root)) return out;
    for (const auto& d : fs::directory_iterator(root)) {
        if (!d.is_directory()) continue;
        const std::string name = d.path().filename().string();
        fs::path pick;
        for (const char* ext : {".gltf", ".glb"})
            if (pick.empty() && fs::exists(d.path() / (name + ext))) pick = d.path() / (name + ext);
        if (pick.empty() && fs::exists(d.path() / "glTF-Binary" / (name + ".glb")))
            pick = d.path() / "glTF-Binary" / (name + ".glb");
        for (const auto& f : fs::recursive_directory_iterator(d.path())) {
            if (!pick.empty()) break;
            const std::string ext = f.path().extension().string();
            if (ext == ".gltf" || ext == ".glb") pick = f.path();
        }
        if (!pick.empty()) out.push_back(pick);
    }
    std::sort(out.begin(), out.end());
    return out;
}

/// extensionsRequired of a .gltf (JSON) file; empty for .glb (read by the compiler).
std::set<std::string> required_extensions(const fs::path& p) {
    std::set<std::string> out;
    if (p.extension() != ".gltf") return out;
    std::ifstream f(p);
    const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
    if (j.is_object() && j.contains("extensionsRequired"))
        for (const auto& e : j["extensionsRequired"]) out.insert(e.get<std::string>());
    return out;
}

TEST(GltfModels, EveryModelCompilesAndRendersFinite) {
    KILN_REQUIRE_ASSETS(assets);
    std::vector<fs::path> models = model_files(assets / "gltf");
    for (const fs::path& p : model_files(assets / "meshes/tinybvh-gltf")) models.push_back(p);
    ASSERT_GT(models.size(), 20u);
    const fs::path dir = test::temp_dir("gltf-models");
    const std::set<std::string> supported = {"KHR_mesh_quantization", "KHR_materials_emissive_strength",
                                             "KHR_materials_ior", "KHR_materials_transmission",
                                             "KHR_texture_transform"};
    size_t rendered = 0;
    for (const fs::path& model : models) {
        SCOPED_TRACE(model.string());
        nlohmann::json scene = {
            {"Materials",
             {{"floor", {{"TYPE", "Diffuse"}, {"RGB", {0.5, 0.5, 0.5}}}},
              {"light", {{"TYPE", "Emitting"}, {"RGB", {1, 1, 1}}, {"EMITTANCE", 5}}}}},
            {"Camera",
             {{"RES", {16, 12}}, {"FOVY", 30}, {"ITERATIONS", 2}, {"DEPTH", 4}, {"FILE", "m"},
              {"EYE", {0, 1, 6}}, {"LOOKAT", {0, 0, 0}}, {"UP", {0, 1, 0}}}},
            {"Objects",
             {{{"TYPE", "cube"}, {"MATERIAL", "floor"}, {"TRANS", {0, -2, 0}}, {"ROTAT", {0, 0, 0}}, {"SCALE", {20, 0.1, 20}}},
              {{"TYPE", "sphere"}, {"MATERIAL", "light"}, {"TRANS", {2, 5, 3}}, {"ROTAT", {0, 0, 0}}, {"SCALE", {2, 2, 2}}}}},
            {"GLTF", {{{"PATH", model.string()}, {"TRANS", {0, 0, 0}}, {"ROT", {0, 0, 0}}, {"SCALE", {1, 1, 1}},
                       {"NodeTransforms", true}}}}};
        const fs::path json = dir / (model.stem().string() + ".json");
        std::ofstream(json) << scene.dump();
        std::string unsupported;
        for (const std::string& e : required_extensions(model))
            if (!supported.count(e)) unsupported = e;
        test::LoadedScene loaded;
        const Status st = test::load_scene(json, dir, loaded);
        if (!unsupported.empty()) {
            ASSERT_FALSE(st.ok()) << "requires " << unsupported;
            EXPECT_NE(st.message().find(unsupported), std::string::npos) << st.message();
            continue;
        }
        ASSERT_TRUE(st.ok()) << st.message();
        for (const bool nee : {true, false}) {
            RenderSettings rs;
            rs.width = 16;
            rs.height = 12;
            rs.max_depth = 4;
            rs.integrator = static_cast<uint32_t>(nee ? IntegratorMode::Path : IntegratorMode::Bsdf);
            std::unique_ptr<cpu::CpuRenderer> r;
            cpu::CpuRenderOptions co;
            co.threads = 1;
            ASSERT_TRUE(test::render(loaded.view, rs, co, 2, r).ok());
            for (float v : r->mean_radiance()) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << "integrator " << nee;
            // The film drops non-finite samples (so the mean stays finite); none may occur.
            EXPECT_EQ(r->totals().nonfinite_samples, 0u) << model << " integrator " << nee;
        }
        ++rendered;
    }
    EXPECT_GT(rendered, 20u);
}

} // namespace
} // namespace kiln
