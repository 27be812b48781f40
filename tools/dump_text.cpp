/// \file
/// Text rendering of a kiln-dump report (the layout is shown in docs/kiln-dump.md).

#include "tools/dump_environment.h"
#include "tools/dump_instancing.h"
#include "tools/dump_report.h"

#include <charconv>
#include <sstream>
#include <string>

namespace kiln {

namespace {

using Json = nlohmann::ordered_json;

/// A number as text: integers exactly, other numbers with 7 significant digits; null as "-".
std::string num(const Json& v) {
    if (v.is_null()) return "-";
    if (v.is_number_unsigned()) return std::to_string(v.get<uint64_t>());
    if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
    if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
    if (v.is_string()) return v.get<std::string>();
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof(buf), v.get<double>(), std::chars_format::general, 7);
    return std::string(buf, res.ptr);
}

/// A number with two decimals ("14.19").
std::string fixed2(const Json& v) {
    char buf[64];
    const auto res = std::to_chars(buf, buf + sizeof(buf), v.get<double>(), std::chars_format::fixed, 2);
    return std::string(buf, res.ptr);
}

std::string vec(const Json& v) {
    std::string s = "(";
    s.append(num(v[0])).append(", ").append(num(v[1])).append(", ").append(num(v[2])).append(")");
    return s;
}

/// Pads `s` to `width` columns (left-aligned, or right-aligned when `right`).
std::string pad(const std::string& s, size_t width, bool right = false) {
    if (s.size() >= width) return s;
    const std::string fill(width - s.size(), ' ');
    return right ? fill + s : s + fill;
}

void line(std::ostringstream& o, const std::string& label, const std::string& value) {
    o << "  " << pad(label, 22) << value << '\n';
}

void render_sections(std::ostringstream& o, const Json& rows) {
    o << "\nSections (" << rows.size() << ")\n";
    o << "  " << pad("#", 3) << pad("kind", 20) << pad("offset", 10, true) << pad("stored", 11, true)
      << pad("uncompressed", 14, true) << "  " << pad("compr", 7) << pad("count x stride", 18)
      << pad("align", 7) << pad("checksum", 19) << pad("ok", 4) << "required\n";
    for (const Json& r : rows) {
        o << "  " << pad(num(r["index"]), 3) << pad(num(r["kind"]), 20) << pad(num(r["offset"]), 10, true)
          << pad(num(r["stored_size"]), 11, true) << pad(num(r["uncompressed_size"]), 14, true) << "  "
          << pad(num(r["compression"]), 7)
          << pad(num(r["element_count"]) + " x " + num(r["element_stride"]), 18)
          << pad(num(r["alignment"]), 7) << pad(num(r["checksum"]), 19)
          << pad(r["checksum_ok"].get<bool>() ? "ok" : "BAD", 4) << num(r["required"])
          << (r["known"].get<bool>() ? "" : " (unknown kind, skipped)") << '\n';
    }
}

/// The issue-7 statistics: SAH terms, EPO, layouts, depth histogram and per-level table.
void render_bvh_details(std::ostringstream& o, const Json& b) {
    if (!b.contains("levels")) return;
    const Json& s = b["sah"];
    line(o, "SAH terms", "interior " + num(s["interior_term"]) + " x C_t + leaf " + num(s["leaf_term"]) +
                             " x C_i (node visits, primitive tests per root-box ray)");
    const Json& e = b["epo"];
    std::string epo = num(e["recomputed"]) + " recomputed, " + num(e["stored"]) + " stored in BvhInfo";
    if (e["recomputed"].is_null()) epo = num(e["stored"]) + " stored in BvhInfo" + (e["stored"].is_null() ? " (none; --epo recomputes)" : "");
    line(o, "EPO", epo + " (C_t " + num(e["traversal_cost"]) + ", C_i " + num(e["intersection_cost"]) + ")");
    for (const char* name : {"binary", "trace", "wide"}) {
        const Json& l = b["layouts"][name];
        const std::string label = std::string("layout ") + name;
        if (l.is_null()) {
            line(o, label, "-");
            continue;
        }
        line(o, label, num(l["nodes"]) + " nodes, " + num(l["node_bytes"]) + " node bytes; " +
                           num(l["bytes_per_triangle"]) + " bytes per triangle (" + num(l["node_bytes_per_triangle"]) +
                           " of them nodes)");
    }
    std::string hist;
    for (const Json& h : b["depth_histogram"]) {
        if (!hist.empty()) hist += ", ";
        hist += num(h["depth"]) + ": " + num(h["leaves"]);
    }
    line(o, "leaf depths", hist.empty() ? "-" : hist + "  (depth: leaves)");
    o << "  levels\n";
    o << "    " << pad("depth", 7) << pad("nodes", 12, true) << pad("leaves", 12, true) << pad("area / root", 14, true)
      << pad("area share %", 14, true) << '\n';
    for (const Json& l : b["levels"]) {
        o << "    " << pad(num(l["depth"]), 7) << pad(num(l["nodes"]), 12, true) << pad(num(l["leaves"]), 12, true)
          << pad(num(l["relative_area"]), 14, true) << pad(fixed2(Json(100.0 * l["area_share"].get<double>())), 14, true)
          << '\n';
    }
}

void render_bvh(std::ostringstream& o, const Json& b, bool two_level) {
    o << (two_level ? "\nBVH (world tree, the TLAS: Blas trees under Instancing)\n" : "\nBVH\n");
    if (b.contains("error")) {
        line(o, "error", num(b["error"]));
        return;
    }
    line(o, "nodes", num(b["nodes"]) + " reachable of " + num(b["node_array_size"]) +
                         " in the array (node 1 is padding)");
    line(o, "interior nodes", num(b["interior_nodes"]));
    const bool instance_leaves = b.contains("instance_leaves") && b["instance_leaves"].get<uint64_t>() != 0;
    line(o, "leaves", num(b["leaf_nodes"]) + " (" + num(b["triangle_leaves"]) + " triangle, " +
                          num(b["analytic_leaves"]) + " analytic" +
                          (instance_leaves ? ", " + num(b["instance_leaves"]) + " instance" : std::string()) + ")");
    const Json& d = b["depth"];
    line(o, "depth max", num(d["max"]));
    line(o, "depth mean", num(d["mean_over_leaves"]) + " over leaves (each leaf weighted 1), " +
                              num(d["mean_over_primitives"]) + " over primitives (leaf weighted by size)");
    const Json& p = b["primitives_per_leaf"];
    line(o, "primitives per leaf", "mean " + num(p["mean"]) + ", max " + num(p["max"]));
    std::string hist;
    for (const Json& h : b["leaf_size_histogram"]) {
        if (!hist.empty()) hist += ", ";
        hist += num(h["size"]) + (h["or_more"].get<bool>() ? "+" : "") + ": " + num(h["leaves"]);
    }
    line(o, "leaf sizes", hist.empty() ? "-" : hist + "  (size: leaves)");
    const Json& s = b["sah"];
    line(o, "SAH cost", num(s["recomputed"]) + " recomputed, " + num(s["stored"]) + " stored in BvhInfo");
    line(o, "SAH constants", "C_t " + num(s["traversal_cost"]) + ", C_i " + num(s["intersection_cost"]) +
                                 " (from " + num(s["constants_from"]) + ")");
    if (!b["build"].is_null()) {
        const Json& bu = b["build"];
        line(o, "builder", num(bu["builder"]) + ", " + num(bu["bin_count"]) + " bins, max leaf " +
                               num(bu["max_leaf_size"]) + ", built in " + num(bu["build_seconds"]) + " s");
    }
    line(o, "bytes per triangle", num(b["bytes_per_triangle"]) + " (BvhNodes + TrianglePositions bytes / triangles)");
    render_bvh_details(o, b);
}

void render_memory(std::ostringstream& o, const Json& m) {
    o << "\nMemory\n";
    o << "  " << pad("kind", 22) << pad("stored", 12, true) << pad("uncompressed", 14, true)
      << pad("% of file", 11, true) << '\n';
    for (const Json& r : m["per_section"]) {
        o << "  " << pad(num(r["kind"]), 22) << pad(num(r["stored_bytes"]), 12, true)
          << pad(num(r["uncompressed_bytes"]), 14, true) << pad(fixed2(r["percent_of_file"]), 11, true)
          << '\n';
    }
    o << "  " << pad("header+table+padding", 22) << pad(num(m["overhead_bytes"]), 12, true) << '\n';
    o << "  " << pad("file", 22) << pad(num(m["file_bytes"]), 12, true)
      << pad(num(m["section_bytes_uncompressed"]), 14, true) << "  (uncompressed: sections only)\n";
}

} // namespace

std::string render_dump_text(const Json& r) {
    std::ostringstream o;
    o << "kiln-dump: " << num(r["file"]) << '\n';
    const Json& v = r["format_version"];
    const Json& rv = r["reader_version"];
    line(o, "format version", num(v["major"]) + "." + num(v["minor"]) + " (this reader: " +
                                  num(rv["major"]) + "." + num(rv["minor"]) + ")");
    line(o, "generator", num(r["generator"]));
    line(o, "source file", num(r["source_file"]));
    line(o, "file size", num(r["file_size"]) + " bytes");
    render_sections(o, r["sections"]);
    if (r.contains("counts")) {
        const Json& c = r["counts"];
        o << "\nCounts\n";
        line(o, "triangles", num(c["triangles"]));
        line(o, "analytic primitives", num(c["analytic_primitives"]) + " (" + num(c["spheres"]) +
                                           " spheres, " + num(c["boxes"]) + " boxes)");
        line(o, "materials", num(c["materials"]));
        line(o, "lights", num(c["lights"]));
        line(o, "textures", num(c["textures"]));
        line(o, "objects", num(c["objects"]));
        o << "\nScene bounds\n";
        line(o, "min", vec(r["bounds"]["min"]));
        line(o, "max", vec(r["bounds"]["max"]));
        const Json& cam = r["camera"];
        o << "\nCamera\n";
        line(o, "eye", vec(cam["eye"]));
        line(o, "lookat", vec(cam["lookat"]));
        line(o, "up", vec(cam["up"]));
        line(o, "fovy", num(cam["fovy_degrees"]) + " degrees (half angle)");
        line(o, "lens radius", num(cam["lens_radius"]) + (cam["lens_radius"].get<double>() == 0.0 ? " (pinhole)" : ""));
        line(o, "focal distance", num(cam["focal_distance"]));
        line(o, "resolution", num(cam["width"]) + " x " + num(cam["height"]));
        line(o, "samples per pixel", num(cam["samples_per_pixel"]));
        line(o, "max depth", num(cam["max_depth"]));
        line(o, "output name", num(cam["output_name"]));
        const bool two_level = r.contains("instancing") && !r["instancing"].is_null();
        render_bvh(o, r["bvh"], two_level);
        render_instancing_text(o, r);
        render_memory(o, r["memory"]);
        if (!r["textures"].empty()) {
            uint64_t total = 0;
            for (const Json& t : r["textures"]) total += t["bytes"].get<uint64_t>();
            o << "\nTextures (" << r["textures"].size() << ", " << total << " bytes of texels)\n";
            for (const Json& t : r["textures"]) {
                o << "  [" << num(t["index"]) << "] " << pad(num(t["name"]), 28) << ' ' << pad(num(t["width"]) + " x " + num(t["height"]), 13)
                  << pad(num(t["mip_count"]) + " levels", 11) << pad(num(t["format"]), 14) << "wrap "
                  << num(t["wrap_s"]) << "/" << num(t["wrap_t"]) << "  " << num(t["bytes"]) << " bytes"
                  << (t["source_file"].is_null() ? "" : "  from " + num(t["source_file"])) << '\n';
            }
        }
        render_environment_text(o, r);
    }
    if (r.contains("materials")) {
        o << "\nMaterials (" << r["materials"].size() << ")\n";
        for (const Json& m : r["materials"]) {
            o << "  [" << num(m["index"]) << "] " << pad(num(m["name"]), 20) << pad(num(m["type"]), 13)
              << "base " << vec(m["base_color"]) << "  emission " << vec(m["emission"]) << "  ior "
              << num(m["ior"]) << "  rough " << num(m["roughness"]) << "  metal " << num(m["metallic"])
              << "  refl_odds " << num(m["reflection_odds"]) << "  transm " << num(m["transmission"])
              << (m["double_sided"].get<bool>() ? "  double-sided" : "");
            if (m.contains("textures")) {
                std::string ids;
                for (const char* k : {"base_color", "metal_rough", "normal", "emission"}) {
                    if (!ids.empty()) ids.push_back('/');
                    ids.append(m["textures"][k].is_null() ? std::string("-") : num(m["textures"][k]));
                }
                if (ids != "-/-/-/-") o << "  textures (base/mr/normal/emission) " << ids;
            }
            o << '\n';
        }
    }
    if (r.contains("objects")) {
        o << "\nObjects (" << r["objects"].size() << ")\n";
        for (const Json& ob : r["objects"]) {
            o << "  [" << num(ob["index"]) << "] " << pad(num(ob["name"]), 20) << pad(num(ob["kind"]), 8)
              << "material " << pad(num(ob["material"]), 4) << " triangles " << num(ob["triangles"])
              << " (dropped " << num(ob["dropped_triangles"]) << ")"
              << (ob["source_file"].is_null() ? "" : "  from " + num(ob["source_file"])) << '\n';
        }
    }
    return o.str();
}

} // namespace kiln
