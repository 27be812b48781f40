#include "bench/trace/report.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>

namespace kiln::bench {
namespace {

std::string fmt(const char* f, double v) {
    char b[64];
    std::snprintf(b, sizeof(b), f, v);
    return b;
}

std::string utc_now() {
    const std::time_t t = std::time(nullptr);
    char b[32];
    std::strftime(b, sizeof(b), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    return b;
}

} // namespace

Status write_report(const std::string& prefix, const std::string& device, const std::vector<Row>& rows) {
    nlohmann::json j;
    j["schema"] = "kiln-trace-bench/1";
    j["date"] = utc_now();
    j["device"] = device;
    j["rows"] = nlohmann::json::array();
    for (const Row& r : rows) {
        j["rows"].push_back({{"scene", r.scene}, {"triangles", r.triangles}, {"analytics", r.analytics},
                             {"kind", r.kind}, {"rays", r.rays}, {"backend", r.backend}, {"layout", r.layout},
                             {"launch_rays", r.launch_rays}, {"threads", r.threads}, {"best_mrays", r.best_mrays},
                             {"median_mrays", r.median_mrays}, {"hit_rate", r.hit_rate}, {"same", r.same},
                             {"ties", r.ties}, {"mismatches", r.mismatches}, {"max_relative_t", r.max_relative_t},
                             {"registers", r.registers}, {"local_bytes", r.local_bytes},
                             {"warps_per_sm", r.warps_per_sm}, {"max_warps_per_sm", r.max_warps_per_sm},
                             {"baseline_ratio", r.baseline_ratio}});
    }
    std::ofstream json(prefix + ".json");
    json << j.dump(1) << "\n";
    if (!json) return Status::error(prefix + ".json: write failed");

    std::ofstream md(prefix + ".md");
    md << "# kiln-trace-bench, " << j["date"].get<std::string>() << "\n\n";
    md << "Device: " << (device.empty() ? "none (CPU rows only)" : device)
       << ". Mrays/s: rays per second of kernel time (CUDA events, best and median of the timed launches) or of "
          "wall time (CPU threads). Check: every result against the CPU reference traversal (same = same primitive "
          "or both miss, tie = another primitive at the same t, mismatch = anything else).\n\n";
    md << "| scene | triangles | rays | backend | layout | Mrays/s best | median | vs base | hit rate | same | ties | "
          "mismatches | max rel t | regs | local B | warps/SM |\n";
    md << "|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const Row& r : rows) {
        md << "| " << r.scene << " | " << r.triangles << " | " << r.kind << " " << r.rays << " | " << r.backend
           << (r.backend == "cpu" ? " x" + std::to_string(r.threads) : "") << " | " << r.layout << " | "
           << fmt("%.1f", r.best_mrays) << " | " << fmt("%.1f", r.median_mrays) << " | "
           << (r.baseline_ratio > 0.0 ? fmt("%.2fx", r.baseline_ratio) : "") << " | " << fmt("%.3f", r.hit_rate)
           << " | " << r.same << " | " << r.ties << " | " << r.mismatches << " | " << fmt("%.1e", r.max_relative_t)
           << " | " << (r.registers ? std::to_string(r.registers) : "") << " | "
           << (r.registers ? std::to_string(r.local_bytes) : "") << " | "
           << (r.max_warps_per_sm ? std::to_string(r.warps_per_sm) + "/" + std::to_string(r.max_warps_per_sm) : "")
           << " |\n";
    }
    if (!md) return Status::error(prefix + ".md: write failed");
    return Status::success();
}

Status read_rows_json(const std::string& path, std::vector<Row>& rows) {
    std::ifstream in(path);
    if (!in) return Status::error(path + ": cannot open");
    nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.contains("rows")) return Status::error(path + ": not a kiln-trace-bench table");
    for (const auto& e : j["rows"]) {
        Row r;
        r.scene = e.value("scene", "");
        r.kind = e.value("kind", "");
        r.backend = e.value("backend", "");
        r.layout = e.value("layout", "");
        r.best_mrays = e.value("best_mrays", 0.0);
        rows.push_back(r);
    }
    return Status::success();
}

void apply_baseline(const std::vector<Row>& baseline, std::vector<Row>& rows) {
    for (Row& r : rows) {
        for (const Row& b : baseline) {
            if (b.scene == r.scene && b.kind == r.kind && b.backend == r.backend && b.layout == r.layout &&
                b.best_mrays > 0.0) {
                r.baseline_ratio = r.best_mrays / b.best_mrays;
            }
        }
    }
}

} // namespace kiln::bench
