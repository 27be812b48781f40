#include "tools/dump_environment.h"

#include <algorithm>
#include <cstdio>
#include <string>

namespace kiln {

using Json = nlohmann::ordered_json;
using format::SectionKind;

Json environments_block(const format::KilnFile& file) {
    Json rows = Json::array();
    const auto envs = file.section<format::EnvironmentMap>(SectionKind::Environments);
    for (size_t i = 0; i < envs.size(); ++i) {
        const format::EnvironmentMap& e = envs[i];
        Json rotation = Json::array();
        for (float v : e.world_from_env) rotation.push_back(v);
        uint64_t bytes = 0;
        for (uint32_t l = 0; l < e.mip_count; ++l)
            bytes += uint64_t{format::mip_extent(e.width, l)} * format::mip_extent(e.height, l) * 12u;
        rows.push_back({{"index", i},
                        {"name", file.string(e.name)},
                        {"source_file", file.string(e.source_file)},
                        {"width", e.width},
                        {"height", e.height},
                        {"mip_count", e.mip_count},
                        {"default", (e.flags & format::kEnvironmentDefault) != 0},
                        {"intensity", e.intensity},
                        {"select_probability", e.select_probability},
                        {"luminance_integral", e.luminance_integral},
                        {"world_from_env", rotation},
                        {"texel_bytes", bytes},
                        {"table_bytes", (uint64_t{e.height} + 1u + uint64_t{e.height} * (e.width + 1u)) * 4u}});
    }
    return rows;
}

Json light_sampling_block(const format::KilnFile& file, size_t max_rows) {
    const auto lights = file.section<format::Light>(SectionKind::Lights);
    const auto table = file.section<format::LightAlias>(SectionKind::LightSampling);
    const bool has_table = !table.empty() && table.size() == lights.size();
    double total = 0.0;
    for (const format::Light& l : lights) total += double(l.power);
    Json rows = Json::array();
    // The strongest lights first.
    std::vector<size_t> order(lights.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return lights[a].power > lights[b].power; });
    for (size_t k = 0; k < order.size() && k < max_rows; ++k) {
        const size_t i = order[k];
        const format::Light& l = lights[i];
        const uint32_t kind = l.kind & format::kLightKindMask;
        Json row = {{"index", i},
                    {"kind", kind == static_cast<uint32_t>(format::LightKind::Triangle)   ? "triangle"
                             : kind == static_cast<uint32_t>(format::LightKind::Analytic) ? "analytic"
                                                                                           : "instance_triangle"},
                    {"primitive", l.index},
                    {"power", l.power},
                    {"area", l.area},
                    {"pmf", has_table ? Json(table[i].pmf) : Json(nullptr)}};
        // Only instanced lights carry the key, so single-level reports stay as they were.
        if (kind == static_cast<uint32_t>(format::LightKind::InstanceTriangle)) {
            row["instance"] = l.kind >> format::kLightInstanceShift;
        }
        rows.push_back(std::move(row));
    }
    return {{"lights", lights.size()}, {"alias_table", has_table}, {"total_power", total}, {"listed", rows}};
}

void render_environment_text(std::ostream& o, const Json& r) {
    char buf[256];
    if (r.contains("environments") && !r["environments"].empty()) {
        o << "\nEnvironment maps (" << r["environments"].size() << ")\n";
        for (const Json& e : r["environments"]) {
            std::snprintf(buf, sizeof(buf), "  [%llu] %-28s %5u x %-5u %2u levels  intensity %-6g env odds %.3f%s",
                          static_cast<unsigned long long>(e["index"].get<uint64_t>()),
                          e["name"].get<std::string>().c_str(), e["width"].get<unsigned>(), e["height"].get<unsigned>(),
                          e["mip_count"].get<unsigned>(), e["intensity"].get<double>(),
                          e["select_probability"].get<double>(), e["default"].get<bool>() ? "  (default)" : "");
            o << buf << "  from " << e["source_file"].get<std::string>() << '\n';
        }
    }
    if (r.contains("light_sampling") && r["light_sampling"]["lights"].get<uint64_t>() > 0) {
        const Json& l = r["light_sampling"];
        std::snprintf(buf, sizeof(buf), "\nLights (%llu, total power %g, %s)\n",
                      static_cast<unsigned long long>(l["lights"].get<uint64_t>()), l["total_power"].get<double>(),
                      l["alias_table"].get<bool>() ? "alias table" : "no LightSampling: found by BSDF sampling only");
        o << buf;
        for (const Json& row : l["listed"]) {
            const std::string kind = row.contains("instance") ? "inst " + std::to_string(row["instance"].get<uint64_t>())
                                                               : row["kind"].get<std::string>();
            std::snprintf(buf, sizeof(buf), "  [%llu] %-8s %-8llu power %-12g area %-10g pmf %s\n",
                          static_cast<unsigned long long>(row["index"].get<uint64_t>()), kind.c_str(),
                          static_cast<unsigned long long>(row["primitive"].get<uint64_t>()), row["power"].get<double>(),
                          row["area"].get<double>(), row["pmf"].is_null() ? "-" : std::to_string(row["pmf"].get<double>()).c_str());
            o << buf;
        }
        if (l["listed"].size() < l["lights"].get<uint64_t>()) {
            o << "  ... " << (l["lights"].get<uint64_t>() - l["listed"].size()) << " more\n";
        }
    }
}

} // namespace kiln
