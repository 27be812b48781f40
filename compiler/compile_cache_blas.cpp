#include "compiler/compile_cache_blas.h"

#include "compiler/compile_cache_products.h"

#include <algorithm>
#include <atomic>
#include <future>
#include <system_error>

namespace kiln::compiler {

namespace {

bool flag(uint32_t v) { return v == 0 || v == 1; }

/// Payloads from this size on are checked on a thread of their own (below it a thread costs about
/// what the check does), at most kMaxDeferredChecks at once (a scene of many instanced meshes
/// checks the rest as they are opened).
constexpr uint64_t kDeferredCheckMinBytes = uint64_t{1} << 20;
constexpr int kMaxDeferredChecks = 4;
std::atomic<int> deferred_checks{0};

/// Starts checking `payload`'s hash on a thread into `out`; false when it is too small, too many
/// run already or no thread is to be had (then the caller checks it now).
bool check_later(const std::shared_ptr<CachedPayload>& payload, std::shared_future<bool>& out) {
    if (payload->bytes().size() < kDeferredCheckMinBytes) return false;
    if (deferred_checks.fetch_add(1) >= kMaxDeferredChecks) {
        deferred_checks.fetch_sub(1);
        return false;
    }
    try {
        out = std::async(std::launch::async, [payload] {
                  const bool ok = payload->matches_hash();
                  deferred_checks.fetch_sub(1);
                  return ok;
              }).share();
        return true;
    } catch (const std::system_error&) {
        deferred_checks.fetch_sub(1);
        return false;
    }
}

/// The entry's payload read back into `s` (views into it), with the counts checked against each
/// other: false when it does not have the layout store_blas_sections writes.
bool parse_blas_sections(std::span<const uint8_t> payload, BlasSections& s) {
    PayloadReader r(payload);
    BlasSectionsHead& h = s.head;
    std::vector<char> error;
    if (!(r.value(h) && r.array(s.materials, 1u << 20) && r.array(error, 1u << 16))) return false;
    s.wide_error.assign(error.begin(), error.end());
    const uint64_t n = h.triangle_count;
    const auto rows = [&](uint32_t has) { return has != 0 ? n : 0; };
    return flag(h.tangents) && flag(h.colors) && flag(h.uv1) && flag(h.first_copies) && n >= 1 &&
           h.unique_triangles >= 1 && h.unique_triangles <= n && h.mesh_triangles == h.unique_triangles &&
           (h.first_copies != 0 || h.unique_triangles == n) && h.node_count >= 2 && h.node_count % 2 == 0 &&
           h.trace_count >= 1 && (s.wide_error.empty() || h.wide_count == 0) && !s.materials.empty() &&
           std::is_sorted(s.materials.begin(), s.materials.end()) && r.aligned_view(s.positions, n) &&
           r.aligned_view(s.attributes, n) && r.aligned_view(s.tangents, rows(h.tangents)) &&
           r.aligned_view(s.colors, rows(h.colors)) && r.aligned_view(s.uv1, rows(h.uv1)) &&
           r.aligned_view(s.first_copy, rows(h.first_copies)) && r.aligned_view(s.nodes, h.node_count) &&
           r.aligned_view(s.trace, h.trace_count) && r.aligned_view(s.wide, h.wide_count) && r.done();
}

} // namespace

CacheKey blas_sections_key(const MeshSourceIR& source, uint64_t source_hash, const BlasBuildSettings& settings) {
    CacheKeyBuilder k(CacheKind::BlasSections);
    add_mesh_rows_key(k, source, source_hash);
    add_bvh_config(k, settings.tree);
    k.value(settings.wide.collapse).value(settings.wide.traversal_cost).value(settings.wide.intersection_cost);
    k.value(settings.wide_bvh);
    return k.key();
}

std::shared_ptr<const BlasSections> load_blas_sections(CompileCache& cache, const CacheKey& key) {
    auto payload = std::make_shared<CachedPayload>();
    if (!cache.load(CacheKind::BlasSections, key, *payload, CompileCache::Read::Deferred)) return nullptr;
    auto s = std::make_shared<BlasSections>();
    if (!parse_blas_sections(payload->bytes(), *s)) {
        cache.reject(CacheKind::BlasSections, key, "not Blas sections of the expected layout");
        return nullptr;
    }
    // The payload hash is checked on another thread while the compile goes on and the output is
    // written (the checked bytes are read from the file a second time: 5 ms of a 33 ms warm
    // dragons7m compile when done first); a small payload, or one past the threads, here.
    if (!check_later(payload, s->verified) && !payload->matches_hash()) {
        cache.reject(CacheKind::BlasSections, key, "corrupt (its payload checksum does not match)");
        return nullptr;
    }
    s->key = key;
    s->entry = std::move(payload);
    return s;
}

void store_blas_sections(CompileCache& cache, const CacheKey& key, const BlasSections& s) {
    PayloadParts w;
    w.value(s.head);
    w.array(std::span<const uint32_t>(s.materials));
    w.array(std::span<const char>(s.wide_error.data(), s.wide_error.size()));
    w.aligned_array(s.positions);
    w.aligned_array(s.attributes);
    w.aligned_array(s.tangents);
    w.aligned_array(s.colors);
    w.aligned_array(s.uv1);
    w.aligned_array(s.first_copy);
    w.aligned_array(s.nodes);
    w.aligned_array(s.trace);
    w.aligned_array(s.wide);
    cache.store(CacheKind::BlasSections, key, w.parts());
}

} // namespace kiln::compiler
