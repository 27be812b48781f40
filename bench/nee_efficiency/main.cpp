/// nee_efficiency: Monte Carlo efficiency 1 / (variance x time) of `--integrator path` (NEE + MIS)
/// against `--integrator bsdf` on compiled scenes, on the CPU or CUDA backend. The variance is the
/// per-pixel variance of a K-sample-per-pixel image, measured over R independent renders (seeds),
/// averaged over pixels and over the luminance channel; time is the render time of one such image.
/// Writes a Markdown table and a JSON file (docs/bench.md). Usage:
///   nee_efficiency --backend cpu|cuda --spp K --runs R --res WxH --out bench/results/nee_cpu scene.kiln...

#include "format/reader.h"
#include "runtime/app/backend.h"
#include "runtime/host/scene_loader.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace kiln;

struct Result {
    std::string scene, mode;
    double mean = 0.0, variance = 0.0, seconds = 0.0, efficiency = 0.0;
};

int run(int argc, char** argv) {
    std::string backend = "cpu", out = "bench/results/nee_efficiency";
    uint32_t spp = 8, runs = 8, width = 128, height = 128, depth = 8;
    std::vector<std::string> scenes;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
        if (a == "--backend") backend = next();
        else if (a == "--spp") spp = uint32_t(std::stoul(next()));
        else if (a == "--runs") runs = uint32_t(std::stoul(next()));
        else if (a == "--depth") depth = uint32_t(std::stoul(next()));
        else if (a == "--res") {
            const std::string r = next();
            if (std::sscanf(r.c_str(), "%ux%u", &width, &height) != 2) return 2;
        } else if (a == "--out") out = next();
        else scenes.push_back(a);
    }
    if (scenes.empty() || runs < 2) {
        std::fprintf(stderr, "usage: nee_efficiency [--backend cpu|cuda] [--spp K] [--runs R>=2] [--res WxH] [--depth N] [--out PREFIX] scene.kiln...\n");
        return 2;
    }
    std::vector<Result> results;
    std::string device;
    for (const std::string& path : scenes) {
        format::KilnFile file;
        if (Status s = format::KilnFile::open(path, file); !s.ok()) {
            std::fprintf(stderr, "%s\n", s.message().c_str());
            return 1;
        }
        SceneView view;
        if (Status s = host::make_scene_view(file, view); !s.ok()) return 1;
        for (IntegratorMode mode : {IntegratorMode::Path, IntegratorMode::Bsdf}) {
            const size_t pixels = size_t{width} * height;
            std::vector<double> sum(pixels, 0.0), sum2(pixels, 0.0);
            double seconds = 0.0;
            for (uint32_t r = 0; r < runs; ++r) {
                RenderSettings rs;
                rs.width = width;
                rs.height = height;
                rs.max_depth = depth;
                rs.seed = r + 1;
                rs.integrator = static_cast<uint32_t>(mode);
                app::BackendOptions bo;
                bo.kind = backend;
                std::unique_ptr<app::RenderBackend> b;
                if (Status s = app::make_backend(view, rs, bo, b); !s.ok()) {
                    std::fprintf(stderr, "%s\n", s.message().c_str());
                    return 1;
                }
                device = b->name();
                if (Status s = b->render_samples(1); !s.ok()) return 1; // warm-up pass, not timed
                const auto t0 = std::chrono::steady_clock::now();
                if (Status s = b->render_samples(spp + 1); !s.ok()) return 1;
                seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                std::vector<float> rgb;
                if (Status s = b->mean_radiance(rgb); !s.ok()) return 1;
                for (size_t p = 0; p < pixels; ++p) {
                    const double l = 0.2126 * double(rgb[3 * p]) + 0.7152 * double(rgb[3 * p + 1]) + 0.0722 * double(rgb[3 * p + 2]);
                    sum[p] += l;
                    sum2[p] += l * l;
                }
            }
            Result res;
            res.scene = std::filesystem::path(path).stem().string();
            res.mode = mode == IntegratorMode::Path ? "path" : "bsdf";
            for (size_t p = 0; p < pixels; ++p) {
                const double m = sum[p] / runs;
                res.mean += m;
                res.variance += (sum2[p] - runs * m * m) / (runs - 1);
            }
            res.mean /= double(pixels);
            res.variance /= double(pixels);
            res.seconds = seconds / runs;
            res.efficiency = res.variance > 0.0 && res.seconds > 0.0 ? 1.0 / (res.variance * res.seconds) : 0.0;
            std::printf("%-24s %-5s mean %.5g variance %.4g time %.4f s efficiency %.4g\n", res.scene.c_str(),
                        res.mode.c_str(), res.mean, res.variance, res.seconds, res.efficiency);
            results.push_back(res);
        }
    }
    const std::time_t now = std::time(nullptr);
    char date[32];
    std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
    std::ofstream md(out + ".md"), js(out + ".json");
    md << "# NEE + MIS vs BSDF sampling: efficiency 1 / (variance x time)\n\n"
       << "Backend " << backend << " (" << device << "), " << width << "x" << height << ", " << spp
       << " spp per image, variance over " << runs << " seeds (luminance, per pixel, averaged), depth " << depth
       << ", " << date << ". Made by bench/nee_efficiency (`nee_efficiency --help`).\n\n"
       << "| scene | integrator | mean | variance | seconds / image | efficiency | path / bsdf |\n"
       << "|---|---|---:|---:|---:|---:|---:|\n";
    js << "{\n  \"backend\": \"" << backend << "\", \"device\": \"" << device << "\", \"date\": \"" << date
       << "\", \"width\": " << width << ", \"height\": " << height << ", \"spp\": " << spp << ", \"runs\": " << runs
       << ", \"depth\": " << depth << ",\n  \"results\": [\n";
    for (size_t i = 0; i < results.size(); ++i) {
        const Result& r = results[i];
        const double gain = (i % 2 == 0 && i + 1 < results.size() && results[i + 1].efficiency > 0.0)
                                ? r.efficiency / results[i + 1].efficiency
                                : 0.0;
        char line[512];
        std::snprintf(line, sizeof(line), "| %s | %s | %.5g | %.4g | %.4f | %.4g | %s |\n", r.scene.c_str(), r.mode.c_str(),
                      r.mean, r.variance, r.seconds, r.efficiency,
                      gain > 0.0 ? (std::to_string(gain).substr(0, 6) + "x").c_str() : "");
        md << line;
        std::snprintf(line, sizeof(line),
                      "    {\"scene\": \"%s\", \"integrator\": \"%s\", \"mean\": %.6g, \"variance\": %.6g, \"seconds\": %.6g, \"efficiency\": %.6g}%s\n",
                      r.scene.c_str(), r.mode.c_str(), r.mean, r.variance, r.seconds, r.efficiency,
                      i + 1 < results.size() ? "," : "");
        js << line;
    }
    js << "  ]\n}\n";
    std::printf("wrote %s.md and %s.json\n", out.c_str(), out.c_str());
    return 0;
}

} // namespace

int main(int argc, char** argv) { return run(argc, argv); }
