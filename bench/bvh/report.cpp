#include "bench/bvh/report.h"

#include <embree3/rtcore_config.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <thread>

namespace kiln::bench {
namespace {

using Json = nlohmann::ordered_json;

Json agreement_json(const HitAgreement& g) {
    return {{"rays", g.rays}, {"same", g.same}, {"ties", g.ties}, {"both_miss", g.both_miss},
            {"mismatches", g.mismatches}};
}

std::string first_line_of(const char* path, const std::string& key) {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
        if (key.empty()) return line;
        if (line.rfind(key, 0) == 0) {
            const size_t colon = line.find(':');
            return colon == std::string::npos ? line : line.substr(colon + 2);
        }
    }
    return "unknown";
}

std::string fmt(double v, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
    return buf;
}

} // namespace

Json row_json(const BenchRow& r) {
    Json j;
    j["builder"] = r.builder;
    j["build_seconds"] = r.build_seconds;
    j["triangles_per_second"] = r.build_seconds > 0.0 ? static_cast<double>(r.triangles) / r.build_seconds : 0.0;
    j["sah_cost"] = r.has_sah ? Json(r.sah) : Json(nullptr);
    j["sah_interior_term"] = r.has_sah ? Json(r.sah_interior) : Json(nullptr);
    j["sah_leaf_term"] = r.has_sah ? Json(r.sah_leaf) : Json(nullptr);
    j["epo_cost"] = r.has_epo ? Json(r.epo) : Json(nullptr);
    j["nodes"] = r.has_sah ? Json(r.nodes) : Json(nullptr);
    j["leaves"] = r.has_sah ? Json(r.leaves) : Json(nullptr);
    j["triangle_refs"] = r.has_sah ? Json(r.triangle_refs) : Json(nullptr);
    j["max_depth"] = r.has_sah ? Json(r.max_depth) : Json(nullptr);
    if (r.has_traversal) {
        j["primary_rays_per_second"] = r.primary_rays_per_s;
        j["diffuse_rays_per_second"] = r.diffuse_rays_per_s;
        j["primary_hits_vs_embree"] = agreement_json(r.primary);
        j["diffuse_hits_vs_embree"] = agreement_json(r.diffuse);
    } else {
        j["primary_rays_per_second"] = nullptr;
        j["diffuse_rays_per_second"] = nullptr;
    }
    return j;
}

Json make_document(const BenchSetup& s, Json inputs) {
    Json d;
    d["benchmark"] = "bvh-vs-embree";
    char date[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(date, sizeof(date), "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
    d["date"] = date;
    d["commit"] = s.commit;
    d["machine"] = {{"cpu", first_line_of("/proc/cpuinfo", "model name")},
                    {"hardware_threads", std::thread::hardware_concurrency()},
                    {"load_average_at_end", first_line_of("/proc/loadavg", "")},
                    {"note", "shared machine: other jobs were running (see load average); timings are noisy"}};
    d["embree_version"] = RTC_VERSION_STRING;
    d["threads"] = s.threads;
    d["rays"] = {{"primary", std::to_string(s.width) + "x" + std::to_string(s.height) + " pinhole, pixel centres"},
                 {"diffuse", "one cosine-weighted ray per primary hit (Embree's hit), origin offset_ray_origin"},
                 {"hit_check", "t within a relative " + fmt(static_cast<double>(s.hit_tolerance), 6) +
                                   " of embree-scene-high, same triangle except for ties"}};
    d["sah"] = {{"traversal_cost", s.traversal_cost}, {"intersection_cost", s.intersection_cost},
                {"max_leaf_size", s.max_leaf_size},
                {"definition", "format/bvh_stats.h: relative to the root area; EPO per Aila, Karras, Laine 2013"}};
    d["timing"] = {{"best_of", s.best_of},
                   {"clock", s.cpu_clock ? "thread CPU seconds / threads" : "wall seconds"}};
    d["inputs"] = std::move(inputs);
    return d;
}

std::string render_markdown(const BenchSetup& s, const Json& doc,
                            const std::vector<std::pair<std::string, std::vector<BenchRow>>>& inputs) {
    std::ostringstream o;
    // The bench's own threads make up most of the load; more than one runnable job beyond them
    // means something else competed for the cores.
    const std::string load = doc["machine"]["load_average_at_end"].get<std::string>();
    const bool loaded = std::strtod(load.c_str(), nullptr) > static_cast<double>(s.threads) + 1.0;
    o << "# BVH builders: Kiln against Embree " << doc["embree_version"].get<std::string>() << "\n\n";
    o << "- date: " << doc["date"].get<std::string>() << ", commit: `" << s.commit << "`\n";
    o << "- machine: " << doc["machine"]["cpu"].get<std::string>() << ", "
      << doc["machine"]["hardware_threads"].get<unsigned>() << " hardware threads, " << s.threads
      << " used; load average at the end: " << load << ". "
      << (loaded ? "**The machine was loaded by other jobs (1-minute load above the threads used + 1): timings are "
                   "noisy.**\n"
                 : "No other load (1-minute load at most the threads used + 1).\n");
    o << "- SAH/EPO from format/bvh_stats with C_t = " << fmt(static_cast<double>(s.traversal_cost), 1)
      << ", C_i = " << fmt(static_cast<double>(s.intersection_cost), 1) << ", max leaf " << s.max_leaf_size
      << " for every builder. Embree's own scenes (embree-scene-*: the wide BVH Embree picks for this CPU; HIGH "
         "with spatial splits, MEDIUM without, the like-for-like peer of kiln-binned) cannot be walked: they give "
         "build time and rtcIntersect1 rates only; embree-tree-* are binary trees from Embree's builder API (rtcBuildBVH) "
         "converted to Kiln's layout and traversed by Kiln.\n";
    o << "- rays: " << s.width << "x" << s.height << " primary, one diffuse bounce per hit; hits checked against "
         "embree-scene-high (t within relative " << fmt(static_cast<double>(s.hit_tolerance), 4)
      << "; \"ties\" = other triangle at the same t).\n";
    o << "- timing: the fastest of " << s.best_of << " traversal runs per row, "
      << (s.cpu_clock ? "rays per thread-CPU second (the tracing threads' CPU time divided by their count, "
                        "--cpu-clock: counts only the time the bench ran on a shared machine)"
                      : "rays per wall-clock second")
      << ".\n";
    for (const auto& [title, rows] : inputs) {
        o << "\n## " << title << "\n\n";
        o << "| builder | build ms | M tris/s | SAH | EPO | refs | depth | primary Mrays/s | diffuse Mrays/s | "
             "hit mismatches (primary / diffuse) |\n";
        o << "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        for (const BenchRow& r : rows) {
            const double mt = r.build_seconds > 0.0 ? 1e-6 * static_cast<double>(r.triangles) / r.build_seconds : 0.0;
            o << "| " << r.builder << " | " << fmt(1000.0 * r.build_seconds, 1) << " | " << fmt(mt, 2) << " | "
              << (r.has_sah ? fmt(r.sah, 2) : "-") << " | " << (r.has_epo ? fmt(r.epo, 2) : "-") << " | "
              << (r.has_sah ? std::to_string(r.triangle_refs) : "-") << " | "
              << (r.has_sah ? std::to_string(r.max_depth) : "-") << " | "
              << (r.has_traversal ? fmt(1e-6 * r.primary_rays_per_s, 2) : "-") << " | "
              << (r.has_traversal ? fmt(1e-6 * r.diffuse_rays_per_s, 2) : "-") << " | ";
            if (r.has_traversal) {
                o << r.primary.mismatches << " (" << r.primary.ties << " ties) / " << r.diffuse.mismatches << " ("
                  << r.diffuse.ties << " ties)";
            } else {
                o << "-";
            }
            o << " |\n";
        }
    }
    return o.str();
}

void write_file(const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
    if (!out) std::fprintf(stderr, "cannot write %s\n", path.c_str());
}

} // namespace kiln::bench
