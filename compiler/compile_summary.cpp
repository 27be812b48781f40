#include "compiler/compile_summary.h"

#include <charconv>
#include <cstdlib>
#include <sys/resource.h>

namespace kiln::compiler {

namespace {

constexpr const char* kSchema = "kiln-compile/1";

/// `v` as the double whose decimal form is the float's shortest one (2.4f -> 2.4, not
/// 2.4000000953674316), so the JSON shows what the float holds and no more.
double json_number(float v) {
    char text[32];
    const auto [end, ec] = std::to_chars(text, text + sizeof(text) - 1, v);
    if (ec != std::errc())
        return static_cast<double>(v);
    *end = '\0';
    return std::strtod(text, nullptr);
}

double total_seconds(const CompileReport& report) {
    double total = 0.0;
    for (const auto& stage : report.stage_seconds)
        total += stage.second;
    return total;
}

/// Primitives per second of the BVH builder alone, in millions; 0 when it took no measurable time.
double build_rate_millions(const CompileReport& report) {
    const double seconds = report.bvh_build_seconds;
    return seconds > 0.0 ? static_cast<double>(report.triangles + report.analytics) / seconds * 1e-6
                         : 0.0;
}

double mib(uint64_t bytes) { return static_cast<double>(bytes) / (1024.0 * 1024.0); }

/// The `cache` object of the --json summary: totals and the counts of each entry kind; null
/// when the compile used no cache.
nlohmann::ordered_json cache_json(const CompileReport& report) {
    if (report.cache_dir.empty()) return nullptr;
    const auto counts = [](const CacheCounts& c) {
        return nlohmann::ordered_json{{"hits", c.hits},       {"misses", c.misses},         {"stored", c.stored},
                                      {"rebuilt", c.rebuilt}, {"bytes_read", c.bytes_read}, {"bytes_written", c.bytes_written}};
    };
    nlohmann::ordered_json kinds = nlohmann::ordered_json::object();
    for (size_t k = 0; k < static_cast<size_t>(CacheKind::Count); ++k)
        kinds[cache_kind_name(static_cast<CacheKind>(k))] = counts(report.cache.kinds[k]);
    nlohmann::ordered_json out = {{"dir", report.cache_dir}};
    out.update(counts(report.cache.total()));
    out["evicted"] = report.cache.evicted;
    out["kinds"] = kinds;
    return out;
}

} // namespace

double peak_rss_mib() {
    rusage usage{}; // Linux: kilobytes
    return getrusage(RUSAGE_SELF, &usage) == 0 ? static_cast<double>(usage.ru_maxrss) / 1024.0
                                               : 0.0;
}

void print_compile_details(const CompileOptions& options, const CompileReport& report,
                           std::FILE* out) {
    for (const auto& [stage, seconds] : report.stage_seconds)
        std::fprintf(out, "  %-16s %9.3f s\n", stage.c_str(), seconds);
    std::fprintf(out, "  %-16s %9.3f s\n", "total", total_seconds(report));
    std::fprintf(out, "  environment maps %llu, textures %llu\n",
                 static_cast<unsigned long long>(report.environments),
                 static_cast<unsigned long long>(report.textures));
    std::fprintf(
        out,
        "  triangles %llu (dropped %llu degenerate), analytic %llu, materials %llu, lights %llu\n",
        static_cast<unsigned long long>(report.triangles),
        static_cast<unsigned long long>(report.dropped_triangles),
        static_cast<unsigned long long>(report.analytics),
        static_cast<unsigned long long>(report.materials),
        static_cast<unsigned long long>(report.lights));
    char epo[48] = "EPO not computed (--epo)";
    if (report.epo_computed)
        std::snprintf(epo, sizeof(epo), "EPO %.3f", static_cast<double>(report.epo_cost));
    std::fprintf(out,
                 "  bvh (%s): %llu nodes, depth %u, %llu triangle references, SAH cost %.3f, %s, "
                 "%.2f M primitives/s (builder %.3f s)\n",
                 options.bvh_builder.c_str(), static_cast<unsigned long long>(report.bvh_nodes),
                 report.bvh_depth, static_cast<unsigned long long>(report.bvh_triangle_refs),
                 static_cast<double>(report.sah_cost), epo, build_rate_millions(report),
                 report.bvh_build_seconds);
    std::fprintf(out, "  wide bvh: %llu nodes\n",
                 static_cast<unsigned long long>(report.wide_bvh_nodes));
    std::fprintf(out,
                 "  instancing: %llu instances of %llu unique meshes, %llu triangles stored, %llu "
                 "effective\n",
                 static_cast<unsigned long long>(report.instances),
                 static_cast<unsigned long long>(report.unique_meshes),
                 static_cast<unsigned long long>(report.stored_triangles),
                 static_cast<unsigned long long>(report.effective_triangles));
    if (report.cache_dir.empty()) {
        std::fprintf(out, "  cache: none\n");
    } else {
        const CacheCounts c = report.cache.total();
        std::fprintf(out,
                     "  cache: %llu hits, %llu misses (%llu rebuilt), %llu stored (%.1f MiB), %.1f MiB read, "
                     "%llu evicted, in %s\n",
                     static_cast<unsigned long long>(c.hits), static_cast<unsigned long long>(c.misses),
                     static_cast<unsigned long long>(c.rebuilt), static_cast<unsigned long long>(c.stored),
                     mib(c.bytes_written), mib(c.bytes_read),
                     static_cast<unsigned long long>(report.cache.evicted), report.cache_dir.c_str());
    }
    std::fprintf(out, "  peak RSS %.1f MiB\n",
                 peak_rss_mib()); // the compiler's host memory high-water mark
}

nlohmann::ordered_json compile_summary_json(const CompileOptions& options,
                                            const CompileReport& report) {
    if (options.to_json) { // a translation, not a compile: no counts, BVH or stages
        return {{"schema", kSchema},
                {"ok", true},
                {"input", options.input},
                {"output", {{"path", report.output}, {"bytes", report.file_bytes}}},
                {"warnings", report.warnings}};
    }
    nlohmann::ordered_json stages = nlohmann::ordered_json::array();
    for (const auto& [stage, seconds] : report.stage_seconds)
        stages.push_back({{"name", stage}, {"seconds", seconds}});
    return {
        {"schema", kSchema},
        {"ok", true},
        {"input", options.input},
        {"output", {{"path", report.output}, {"bytes", report.file_bytes}}},
        {"counts",
         {{"triangles", report.triangles},
          {"dropped_triangles", report.dropped_triangles},
          {"analytic", report.analytics},
          {"materials", report.materials},
          {"lights", report.lights},
          {"environments", report.environments},
          {"textures", report.textures},
          {"instances", report.instances},
          {"unique_meshes", report.unique_meshes},
          {"stored_triangles", report.stored_triangles},
          {"effective_triangles", report.effective_triangles}}},
        {"bvh",
         {{"builder", options.bvh_builder},
          {"nodes", report.bvh_nodes},
          {"depth", report.bvh_depth},
          {"triangle_refs", report.bvh_triangle_refs},
          {"sah_cost", json_number(report.sah_cost)},
          {"epo",
           report.epo_computed ? nlohmann::ordered_json(json_number(report.epo_cost)) : nullptr},
          {"wide_nodes", report.wide_bvh_nodes},
          {"build_seconds", json_number(static_cast<float>(report.bvh_build_seconds))}}},
        {"stages", stages},
        {"total_seconds", total_seconds(report)},
        {"peak_rss_mib", peak_rss_mib()},
        {"cache", cache_json(report)},
        {"warnings", report.warnings},
    };
}

nlohmann::ordered_json compile_failure_json(const CompileOptions& options,
                                            const CompileReport& report, const std::string& error) {
    return {
        {"schema", kSchema},           {"ok", false}, {"input", options.input}, {"error", error},
        {"warnings", report.warnings},
    };
}

} // namespace kiln::compiler
