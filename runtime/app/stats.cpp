#include "runtime/app/stats.h"

#include "runtime/app/progress.h"

#include <cstdio>
#include <sys/resource.h>

namespace kiln::app {
namespace {

std::string json_string(const std::string& s) {
    std::string out = "\"";
    for (const char ch : s) {
        const auto c = static_cast<unsigned char>(ch);
        switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        default:
            if (c < 0x20) {
                char buf[8];
                std::snprintf(buf, sizeof(buf), "\\u%04x", c);
                out += buf;
            } else {
                out += ch;
            }
        }
    }
    return out + "\"";
}

std::string num(double v) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.6g", v);
    return buf;
}

std::string num(uint64_t v) { return std::to_string(v); }

} // namespace

uint64_t peak_rss_bytes() {
    rusage usage{};
    if (getrusage(RUSAGE_SELF, &usage) != 0) return 0;
    return static_cast<uint64_t>(usage.ru_maxrss) * 1024u; // Linux reports kilobytes
}

std::string format_stats(const RenderStats& s) {
    char rays[32], rate[32], line[256];
    format_si(static_cast<double>(s.rays), rays, sizeof(rays));
    format_si(s.rays_per_second(), rate, sizeof(rate));
    std::string out;
    auto add = [&](const char* fmt, auto... args) {
        std::snprintf(line, sizeof(line), fmt, args...);
        out += line;
    };
    add("scene            %s (%.2f MiB file, %.2f MiB scene data)\n", s.scene.c_str(),
        static_cast<double>(s.file_bytes) / 1048576.0, static_cast<double>(s.scene_bytes) / 1048576.0);
    add("image            %ux%u, %u/%u spp%s, depth %u, seed %u, RR %s\n", s.width, s.height,
        s.spp_rendered, s.spp_requested, s.time_limit_hit ? " (time limit)" : "", s.max_depth,
        s.seed, s.russian_roulette ? "on" : "off");
    if (s.target_noise > 0.0) {
        add("adaptive         target noise %g, min spp %u, goal %s\n", s.target_noise, s.min_spp,
            s.adaptive_goal.c_str());
        add("spp per pixel    min %u, mean %.1f, median %.0f, p90 %.0f, max %u; %.1f %% stopped early\n",
            s.spp.min, s.spp.mean, s.spp.median, s.spp.p90, s.spp.max, 100.0 * s.spp.stopped_early);
        const DecisionTimes& d = s.spp.timing;
        if (d.on_device != 0) {
            add("decisions        %u, %u on the device: %.3f s\n", d.decisions, d.on_device, d.device_s);
        }
        if (d.on_device != d.decisions || d.decisions == 0) {
            add("decisions        %u on the host: %.3f s (sums %.3f, rule %.3f, stop words %.3f)\n",
                d.decisions - d.on_device, d.read_s + d.rule_s + d.write_s, d.read_s, d.rule_s, d.write_s);
        }
    }
    add("backend          %s, %u threads\n", s.backend.c_str(), s.threads);
    add("rays traced      %srays (%llu samples)\n", rays, static_cast<unsigned long long>(s.samples));
    add("rays/s           %srays/s\n", rate);
    if (s.nonfinite_samples) {
        add("non-finite       %llu samples\n", static_cast<unsigned long long>(s.nonfinite_samples));
    }
    if (!s.cuda.device_name.empty()) {
        const double gbps = s.cuda.upload_seconds > 0.0 ? static_cast<double>(s.cuda.upload_bytes) / s.cuda.upload_seconds * 1e-9 : 0.0;
        add("device           %s\n", s.cuda.device_name.c_str());
        add("cuda context     %.3f s\n", s.cuda.context_seconds);
        add("upload           %.3f s, %.2f MiB, %.2f GB/s\n", s.cuda.upload_seconds,
            static_cast<double>(s.cuda.upload_bytes) / 1048576.0, gbps);
        add("device memory    %.0f MiB free before, %.0f MiB after, %.0f MiB total\n",
            static_cast<double>(s.cuda.device_free_before) / 1048576.0,
            static_cast<double>(s.cuda.device_free_after) / 1048576.0,
            static_cast<double>(s.cuda.device_total) / 1048576.0);
        add("device buffers   scene %.2f MiB, film %.2f MiB, path queues %.2f MiB (%llu paths/wave)\n",
            static_cast<double>(s.cuda.scene_bytes) / 1048576.0, static_cast<double>(s.cuda.film_bytes) / 1048576.0,
            static_cast<double>(s.cuda.queue_bytes) / 1048576.0, static_cast<unsigned long long>(s.cuda.path_capacity));
        add("pipeline         %s, sort %s, compact %s\n", s.pipeline.c_str(), s.sort ? "on" : "off",
            s.compact ? "on" : "off");
        add("stage ms         generate %.1f, intersect %.1f, sort %.1f, shade %.1f, compact %.1f, accumulate %.1f\n",
            s.stage_ms.generate_ms, s.stage_ms.intersect_ms, s.stage_ms.sort_ms, s.stage_ms.shade_ms, s.stage_ms.compact_ms, s.stage_ms.accumulate_ms);
    }
    add("map+validate     %.3f s\n", s.map_validate_s);
    if (s.context_prewarm_s > 0.0) add("cuda context     %.3f s beside map+validate (prewarmed)\n", s.context_prewarm_s);
    add("scene view       %.3f s\n", s.scene_view_s);
    add("render           %.3f s\n", s.render_s);
    add("write            %.3f s\n", s.write_s);
    add("total            %.3f s\n", s.total_s);
    add("first sample     %.3f s after start\n", s.time_to_first_sample_s);
    add("peak RSS         %.1f MiB\n", static_cast<double>(s.peak_rss_bytes) / 1048576.0);
    return out;
}

std::string stats_json(const RenderStats& s) {
    std::string o = "{\n";
    auto field = [&](const char* name, const std::string& value, bool last = false) {
        o += "  \"";
        o += name;
        o += "\": " + value + (last ? "\n" : ",\n");
    };
    field("scene", json_string(s.scene));
    std::string outputs = "[";
    for (size_t i = 0; i < s.outputs.size(); ++i) {
        outputs += (i ? ", " : "") + json_string(s.outputs[i]);
    }
    field("outputs", outputs + "]");
    field("backend", json_string(s.backend));
    field("threads", num(uint64_t{s.threads}));
    field("width", num(uint64_t{s.width}));
    field("height", num(uint64_t{s.height}));
    field("spp_requested", num(uint64_t{s.spp_requested}));
    field("spp_rendered", num(uint64_t{s.spp_rendered}));
    if (s.target_noise > 0.0) {
        field("adaptive", "{\"target_noise\": " + num(s.target_noise) + ", \"min_spp\": " + num(uint64_t{s.min_spp}) +
                              ", \"spp_min\": " + num(uint64_t{s.spp.min}) + ", \"spp_mean\": " + num(s.spp.mean) +
                              ", \"spp_median\": " + num(s.spp.median) + ", \"spp_p90\": " + num(s.spp.p90) +
                              ", \"spp_max\": " + num(uint64_t{s.spp.max}) +
                              ", \"stopped_early\": " + num(s.spp.stopped_early) +
                              ", \"decisions\": " + num(uint64_t{s.spp.timing.decisions}) +
                              ", \"decisions_on_device\": " + num(uint64_t{s.spp.timing.on_device}) +
                              ", \"decision_seconds\": {\"read\": " + num(s.spp.timing.read_s) + ", \"rule\": " +
                              num(s.spp.timing.rule_s) + ", \"write\": " + num(s.spp.timing.write_s) +
                              ", \"device\": " + num(s.spp.timing.device_s) + "}" +
                              ", \"goal\": \"" + s.adaptive_goal + "\"}");
    }
    field("max_depth", num(uint64_t{s.max_depth}));
    field("seed", num(uint64_t{s.seed}));
    field("russian_roulette", s.russian_roulette ? "true" : "false");
    field("time_limit_hit", s.time_limit_hit ? "true" : "false");
    field("samples", num(s.samples));
    field("rays", num(s.rays));
    field("rays_per_second", num(s.rays_per_second()));
    field("nonfinite_samples", num(s.nonfinite_samples));
    field("stage_seconds", "{\"map_validate\": " + num(s.map_validate_s) + ", \"scene_view\": " +
                               num(s.scene_view_s) + ", \"render\": " + num(s.render_s) +
                               ", \"write\": " + num(s.write_s) + ", \"total\": " +
                               num(s.total_s) + "}");
    field("time_to_first_sample_seconds", num(s.time_to_first_sample_s));
    field("context_prewarm_seconds", num(s.context_prewarm_s));
    if (!s.cuda.device_name.empty()) {
        field("cuda", "{\"device\": " + json_string(s.cuda.device_name) + ", \"context_seconds\": " +
                          num(s.cuda.context_seconds) + ", \"upload_seconds\": " + num(s.cuda.upload_seconds) +
                          ", \"upload_bytes\": " + num(s.cuda.upload_bytes) +
                          ", \"device_free_before\": " + num(s.cuda.device_free_before) +
                          ", \"device_free_after\": " + num(s.cuda.device_free_after) +
                          ", \"device_total\": " + num(s.cuda.device_total) +
                          ", \"pipeline\": " + json_string(s.pipeline) + ", \"sort\": " + (s.sort ? "true" : "false") +
                          ", \"compact\": " + (s.compact ? "true" : "false") +
                          ", \"scene_bytes\": " + num(s.cuda.scene_bytes) + ", \"film_bytes\": " + num(s.cuda.film_bytes) +
                          ", \"queue_bytes\": " + num(s.cuda.queue_bytes) + ", \"path_capacity\": " + num(s.cuda.path_capacity) + "}");
        field("stage_ms", "{\"generate\": " + num(s.stage_ms.generate_ms) + ", \"intersect\": " + num(s.stage_ms.intersect_ms) +
                              ", \"sort\": " + num(s.stage_ms.sort_ms) + ", \"shade\": " + num(s.stage_ms.shade_ms) +
                              ", \"compact\": " + num(s.stage_ms.compact_ms) + ", \"accumulate\": " + num(s.stage_ms.accumulate_ms) + "}");
    }
    field("peak_rss_bytes", num(s.peak_rss_bytes));
    field("scene_bytes", num(s.scene_bytes));
    field("file_bytes", num(s.file_bytes), true);
    return o + "}\n";
}

} // namespace kiln::app
