#pragma once
/// \file
/// kiln-render's command line: the options, their checks (runtime/app/option_checks.h) and the
/// CUDA-only ones that the CPU ignores, apart from main() so it stays about rendering.

#include <cstdint>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace kiln::app {

struct RenderOptions {
    std::string scene;
    std::string output;
    uint32_t spp = 0;   // 0 = scene ITERATIONS; the upper bound with --target-noise
    double target_noise = 0.0; // 0 = uniform sampling; else the relative error pixels stop at
    uint32_t min_spp = 0;      // 0 = default_min_spp(spp) (runtime/app/adaptive.h)
    std::string adaptive_goal; // "mean" or "pixel"; empty = kDefaultAdaptiveGoal (adaptive.h)
    uint32_t depth = 0; // 0 = scene DEPTH
    uint32_t seed = 0;
    std::string res;
    std::string backend = "auto";
    uint32_t threads = 0;
    uint32_t tile = 16;
    double time_limit = 0.0;
    std::vector<std::string> aovs;
    bool stats = false;
    std::string stats_json; ///< "-" = standard output
    bool quiet = false;
    std::string png_encoding = "srgb";
    std::string exr_type = "float";
    std::string rr = "on";
    std::string pipeline = "megakernel";
    std::string sort = "off";
    std::string shade_kernels = "unified";
    std::string gpu_textures = "hardware";
    std::string gpu_bvh = "trace";
    std::string cpu_bvh = "wide";
    std::string path_regen = "on";
    std::string spread_samples = "auto";
    std::string gpu_bvh_order = "octant";
    std::string compact = "on";
    uint32_t samples_per_wave = 4;
    std::string integrator = "path";
    std::string env; // empty = the scene's own map
    std::string checkpoint;
    double checkpoint_every = 300.0;
    std::string resume;
    double partial_every = 0.0;
    std::string gpus; // empty: one device
    std::string display_server;            ///< tev's HOST:PORT (runtime/app/display_client.h)
    double display_interval = 2.0;         ///< seconds between two updates of the viewer
    std::vector<std::string> display_aovs; ///< empty: the --aov ones; "none": R, G, B only
};

/// Largest --threads value (a typo such as 100000 would otherwise start that many threads).
inline constexpr uint32_t kMaxThreads = 4096;

/// Declares every option of kiln-render on `cli`, writing into `options`.
void add_render_options(CLI::App& cli, RenderOptions& options);

/// The options given on this command line that only the CUDA backend uses ("--pipeline", ...).
std::vector<std::string> cuda_only_options_given(const CLI::App& cli);

/// `kiln-render --version`: tool version, the .kiln format it reads, the backends built.
std::string version_text();

} // namespace kiln::app
