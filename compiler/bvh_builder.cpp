#include "compiler/bvh_builder.h"

#include "compiler/bvh_binned_builder.h"
#include "compiler/bvh_build_types.h"
#include "compiler/bvh_sbvh.h"
#include "compiler/bvh_task_queue.h"
#include "format/bvh_stats.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace kiln::compiler {
namespace {

using format::BvhNode;
using format::kLeafAnalyticBit;

using bvh::BuildNode;
using bvh::NodeArena;
using bvh::PrimRef;

/// The part of a traversal node that is the build node's as it is: its box and its leaf count.
void copy_box_and_count(const BuildNode& b, BvhNode& node) {
    for (int k = 0; k < 3; ++k) {
        node.bounds_min[k] = b.lo[k];
        node.bounds_max[k] = b.hi[k];
    }
    node.count = b.count;
}

/// Writes the traversal layout depth-first: at an interior node a pair is allocated at the end,
/// then the left subtree is written, then the right. Leaves are met in PrimRef order (every
/// builder leaves refs in leaf order), so a leaf's first primitive is the running count of its
/// kind; the orders are the refs' ids in that order.
void emit_tree(const BuildNode* build, uint32_t node_count, const PrimRef* refs, uint32_t ref_count,
               BvhBuildResult& out) {
    out.nodes.reserve(node_count);
    bvh::advise_huge_pages(out.nodes.data(), node_count * sizeof(BvhNode));
    out.nodes.resize(node_count);
    out.nodes[1] = BvhNode{};
    struct Item {
        uint32_t from, to;
    };
    std::vector<Item> stack;
    stack.reserve(2 * format::kMaxBvhDepth + 2);
    stack.push_back({0, 0});
    uint32_t next = 2, next_tri = 0, next_ana = 0;
    while (!stack.empty()) {
        const Item it = stack.back();
        stack.pop_back();
        const BuildNode& b = build[it.from];
        BvhNode& node = out.nodes[it.to];
        copy_box_and_count(b, node);
        if (b.count != 0) {
            const uint32_t n = b.count & format::kLeafCountMask;
            uint32_t& cursor = (b.count & kLeafAnalyticBit) != 0 ? next_ana : next_tri;
            node.first = cursor;
            cursor += n;
            continue;
        }
        node.first = next;
        next += 2;
        stack.push_back({b.first + 1, node.first + 1});
        stack.push_back({b.first, node.first});
    }
    out.nodes.resize(next);
    out.triangle_order.resize(next_tri);
    out.analytic_order.resize(next_ana);
    uint32_t t = 0, a = 0;
    for (uint32_t i = 0; i < ref_count; ++i) {
        if (refs[i].analytic()) {
            out.analytic_order[a++] = refs[i].id();
        } else {
            out.triangle_order[t++] = refs[i].id();
        }
    }
}

/// Where a leaf's primitives start in their kind's leaf-ordered array: refs are in leaf order, so
/// a leaf starting at ref r starts at the number of refs of its kind before r. `analytic_at`
/// lists the positions of the analytic refs in increasing order.
uint32_t leaf_first(uint32_t r, bool analytic, const std::vector<uint32_t>& analytic_at) {
    const uint32_t before = analytic_at.empty() ? 0u
                                                : static_cast<uint32_t>(std::lower_bound(analytic_at.begin(), analytic_at.end(), r) -
                                                                        analytic_at.begin());
    return analytic ? before : r - before;
}

/// v.resize(count) of an empty vector, with its memory first advised for huge pages and faulted in
/// on every thread (the resize then only writes).
template <class T> void prefaulted_resize(std::vector<T>& v, size_t count, uint32_t threads) {
    v.reserve(count);
    bvh::advise_huge_pages(v.data(), count * sizeof(T));
    bvh::prefault_parallel(v.data(), count * sizeof(T), threads,
                           [](uint32_t t, uint32_t steps, const auto& fn) { parallel_chunks(t, steps, fn); });
    v.resize(count);
}

/// Where emit_subtree writes: the node array and both leaf orders.
struct EmitTarget {
    BvhNode* nodes;
    uint32_t* triangle_order;
    uint32_t* analytic_order;
};

/// emit_tree's depth-first layout for the subtree of build node `from`, written at `to` with its
/// descendants' pairs from `next` on; each leaf also writes its refs' ids into its kind's order.
void emit_subtree(const BuildNode* build, const PrimRef* refs, uint32_t from, uint32_t to, uint32_t next,
                  const std::vector<uint32_t>& analytic_at, const EmitTarget& out) {
    struct Item {
        uint32_t from, to;
    };
    Item stack[2 * format::kMaxBvhDepth + 4];
    uint32_t top = 0;
    stack[top++] = {from, to};
    while (top != 0) {
        const Item it = stack[--top];
        const BuildNode& b = build[it.from];
        BvhNode& node = out.nodes[it.to];
        copy_box_and_count(b, node);
        if (b.count != 0) {
            const bool analytic = (b.count & kLeafAnalyticBit) != 0;
            node.first = leaf_first(b.first, analytic, analytic_at);
            uint32_t* order = (analytic ? out.analytic_order : out.triangle_order) + node.first;
            const PrimRef* r = refs + b.first;
            const uint32_t n = b.count & format::kLeafCountMask;
            for (uint32_t i = 0; i < n; ++i) order[i] = r[i].id();
            continue;
        }
        node.first = next;
        next += 2;
        stack[top++] = {b.first + 1, node.first + 1};
        stack[top++] = {b.first, node.first};
    }
}

/// The same layout as emit_tree, from a build whose subtree node counts are known: the top of the
/// tree is laid out serially until the subtrees are small, which are then written in parallel at
/// the offsets their sizes give, each with its leaves' entries of the leaf orders. `analytics`:
/// how many of the refs are analytic (when none, no pass over the refs is needed to place them).
void emit_tree_parallel(const BuildNode* build, const uint32_t* sizes, const PrimRef* refs, uint32_t ref_count,
                        uint32_t analytics, uint32_t threads, BvhBuildResult& out) {
    const uint32_t node_count = sizes[0] + 1; // + the padding node
    prefaulted_resize(out.nodes, node_count, threads);
    prefaulted_resize(out.triangle_order, ref_count - analytics, threads);
    prefaulted_resize(out.analytic_order, analytics, threads);

    // Positions of the analytic refs, in increasing order (leaf_first's lookup).
    std::vector<uint32_t> analytic_at(analytics);
    if (analytics != 0) {
        const uint32_t chunks = std::max(1u, ref_count / bvh::kChunkPrims);
        auto chunk_begin = [&](uint32_t c) { return static_cast<uint32_t>(uint64_t{ref_count} * c / chunks); };
        std::vector<uint32_t> analytic_in(chunks + 1, 0);
        parallel_chunks(threads, chunks, [&](uint32_t c) {
            uint32_t a = 0;
            for (uint32_t i = chunk_begin(c); i < chunk_begin(c + 1); ++i) a += refs[i].analytic() ? 1u : 0u;
            analytic_in[c + 1] = a;
        });
        for (uint32_t c = 0; c < chunks; ++c) analytic_in[c + 1] += analytic_in[c];
        parallel_chunks(threads, chunks, [&](uint32_t c) {
            uint32_t a = analytic_in[c];
            if (a == analytic_in[c + 1]) return; // none here (analytics are usually few)
            for (uint32_t i = chunk_begin(c); i < chunk_begin(c + 1); ++i) {
                if (refs[i].analytic()) analytic_at[a++] = i;
            }
        });
    }

    struct Job {
        uint32_t from, to, next;
    };
    const uint32_t small = std::max(4096u, node_count / (8 * threads));
    std::vector<Job> jobs, stack{{0, 0, 2}};
    while (!stack.empty()) {
        const Job j = stack.back();
        stack.pop_back();
        const BuildNode& b = build[j.from];
        if (b.count != 0 || sizes[j.from] <= small) {
            jobs.push_back(j);
            continue;
        }
        BvhNode& node = out.nodes[j.to];
        for (int k = 0; k < 3; ++k) {
            node.bounds_min[k] = b.lo[k];
            node.bounds_max[k] = b.hi[k];
        }
        node.count = 0;
        node.first = j.next;
        stack.push_back({b.first + 1, j.next + 1, j.next + 2 + sizes[b.first] - 1});
        stack.push_back({b.first, j.next, j.next + 2});
    }
    const EmitTarget target{out.nodes.data(), out.triangle_order.data(), out.analytic_order.data()};
    parallel_chunks(threads, static_cast<uint32_t>(jobs.size()), [&](uint32_t c) {
        emit_subtree(build, refs, jobs[c].from, jobs[c].to, jobs[c].next, analytic_at, target);
    });
}

bool finite3(const float* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

bool valid_box(const float* lo, const float* hi) {
    return finite3(lo) && finite3(hi) && lo[0] <= hi[0] && lo[1] <= hi[1] && lo[2] <= hi[2];
}

/// One PrimRef per primitive, triangles first, then analytic primitives, then instances (ids
/// after the analytic ones: both share the non-triangle leaf order until split_instance_leaves);
/// false (and `bad` set) on non-finite input.
bool make_refs(std::span<const format::TrianglePositions> triangles,
               std::span<const format::AnalyticPrimitive> analytics, std::span<const format::Instance> instances,
               uint32_t threads, PrimRef* refs, std::string& bad) {
    const uint32_t nt = static_cast<uint32_t>(triangles.size());
    const uint32_t na = static_cast<uint32_t>(analytics.size());
    const uint32_t n = nt + na + static_cast<uint32_t>(instances.size());
    const uint32_t chunks = std::max(1u, n / bvh::kChunkPrims);
    std::vector<uint32_t> first_bad(chunks, 0xffffffffu);
    parallel_chunks(threads, chunks, [&](uint32_t c) {
        const uint32_t b = static_cast<uint32_t>(uint64_t{n} * c / chunks);
        const uint32_t e = static_cast<uint32_t>(uint64_t{n} * (c + 1) / chunks);
        for (uint32_t i = b; i < e; ++i) {
            if (i < nt) {
                const format::TrianglePositions& t = triangles[i];
                if (!finite3(t.p0) || !finite3(t.p1) || !finite3(t.p2)) {
                    first_bad[c] = std::min(first_bad[c], i);
                    continue;
                }
                float lo[3], hi[3];
                for (int k = 0; k < 3; ++k) {
                    lo[k] = std::min(std::min(t.p0[k], t.p1[k]), t.p2[k]);
                    hi[k] = std::max(std::max(t.p0[k], t.p1[k]), t.p2[k]);
                }
                refs[i] = PrimRef::make(lo, hi, i, false);
            } else if (i < nt + na) {
                const format::AnalyticPrimitive& a = analytics[i - nt];
                if (!valid_box(a.bounds_min, a.bounds_max)) {
                    first_bad[c] = std::min(first_bad[c], i);
                    continue;
                }
                refs[i] = PrimRef::make(a.bounds_min, a.bounds_max, i - nt, true);
            } else {
                const format::Instance& inst = instances[i - nt - na];
                if (!valid_box(inst.bounds_min, inst.bounds_max)) {
                    first_bad[c] = std::min(first_bad[c], i);
                    continue;
                }
                refs[i] = PrimRef::make(inst.bounds_min, inst.bounds_max, i - nt, bvh::PrimKind::Instance);
            }
        }
    });
    for (uint32_t c = 0; c < chunks; ++c) {
        if (first_bad[c] == 0xffffffffu) continue;
        const uint32_t i = first_bad[c];
        bad = i < nt        ? "triangle " + std::to_string(i) + " has a non-finite vertex"
              : i < nt + na ? "analytic primitive " + std::to_string(i - nt) + " has non-finite or inverted bounds"
                            : "instance " + std::to_string(i - nt - na) + " has non-finite or inverted bounds";
        return false;
    }
    return true;
}

/// The builder leaves analytic primitives and instances in one leaf order (ids >= `analytics` are
/// instances; make_leaf never mixes them in a leaf): splits it into out.analytic_order and
/// out.instance_order and gives instance leaves kLeafInstanceBit and their first index in
/// instance order.
void split_instance_leaves(uint32_t analytics, BvhBuildResult& out) {
    const std::vector<uint32_t> combined = std::move(out.analytic_order);
    // instances_before[p]: instances among combined[0, p).
    std::vector<uint32_t> instances_before(combined.size() + 1, 0);
    for (size_t p = 0; p < combined.size(); ++p)
        instances_before[p + 1] = instances_before[p] + (combined[p] >= analytics ? 1u : 0u);
    out.analytic_order.clear();
    out.instance_order.clear();
    for (uint32_t id : combined) {
        if (id >= analytics) out.instance_order.push_back(id - analytics);
        else out.analytic_order.push_back(id);
    }
    for (size_t i = 0; i < out.nodes.size(); ++i) {
        BvhNode& node = out.nodes[i];
        if (i == 1 || node.count == 0 || (node.count & kLeafAnalyticBit) == 0) continue;
        const uint32_t n = node.count & format::kLeafCountMask;
        const uint32_t before = instances_before[node.first];
        if (combined[node.first] >= analytics) {
            node.first = before;
            node.count = n | format::kLeafInstanceBit;
        } else {
            node.first -= before;
        }
    }
}

} // namespace

const char* bvh_builder_name(uint32_t builder) {
    switch (static_cast<BvhBuilder>(builder)) {
    case BvhBuilder::Binned: return "binned";
    case BvhBuilder::Sweep: return "sweep";
    case BvhBuilder::Sbvh: return "sbvh";
    }
    return "unknown";
}

Status build_bvh(std::span<const format::TrianglePositions> triangles,
                 std::span<const format::AnalyticPrimitive> analytics, const BvhBuildConfig& config,
                 BvhBuildResult& out) {
    return build_bvh(triangles, analytics, {}, config, out);
}

Status build_bvh(std::span<const format::TrianglePositions> triangles,
                 std::span<const format::AnalyticPrimitive> analytics, std::span<const format::Instance> instances,
                 const BvhBuildConfig& config, BvhBuildResult& out) {
    const auto start = std::chrono::steady_clock::now();
    out = BvhBuildResult{};
    if (triangles.empty() && analytics.empty() && instances.empty())
        return Status::error("BVH build: the scene has no primitives");
    constexpr size_t kMaxPrims = format::kLeafCountMask / 2; // room for SBVH duplicates
    if (triangles.size() + analytics.size() + instances.size() > kMaxPrims) {
        return Status::error("BVH build: more than " + std::to_string(kMaxPrims) + " primitives");
    }
    const uint32_t bins = std::clamp<uint32_t>(config.bin_count, 2, bvh::kMaxBins);
    const uint32_t leaf_size = std::clamp<uint32_t>(config.max_leaf_size, 1, 1024);
    if (!(config.traversal_cost >= 0.0f) || !(config.intersection_cost > 0.0f) ||
        !std::isfinite(config.traversal_cost) || !std::isfinite(config.intersection_cost)) {
        return Status::error("BVH build: SAH costs must be finite, C_t >= 0 and C_i > 0");
    }
    const uint32_t kind = static_cast<uint32_t>(config.builder);
    if (kind > static_cast<uint32_t>(BvhBuilder::Sbvh)) return Status::error("BVH build: unknown builder");
    uint32_t threads = config.threads != 0 ? config.threads : std::thread::hardware_concurrency();
    threads = std::max(threads, 1u);

    const uint32_t others = static_cast<uint32_t>(analytics.size() + instances.size());
    const uint32_t n = static_cast<uint32_t>(triangles.size()) + others;
    auto refs = bvh::big_array<PrimRef>(n);
    std::string bad;
    if (!make_refs(triangles, analytics, instances, threads, refs.get(), bad)) return Status::error("BVH build: " + bad);

    if (config.builder == BvhBuilder::Sbvh) {
        bvh::SbvhParams p;
        p.bins = bins;
        p.leaf_size = leaf_size;
        p.ct = config.traversal_cost;
        p.ci = config.intersection_cost;
        p.alpha = std::max(0.0f, config.sbvh_alpha);
        p.max_duplication = std::max(0.0f, config.sbvh_max_duplication);
        p.threads = threads;
        std::vector<PrimRef> leaf_refs;
        std::unique_ptr<NodeArena> arena = bvh::build_sbvh(triangles, std::span<const PrimRef>(refs.get(), n), p, leaf_refs);
        refs.reset();
        emit_tree(arena->data(), arena->node_count(), leaf_refs.data(), static_cast<uint32_t>(leaf_refs.size()), out);
    } else {
        NodeArena arena(bvh::BinnedSahBuilder::arena_nodes(n, threads));
        bvh::BinnedSahBuilder builder(refs.get(), n, arena, bins, leaf_size, config.traversal_cost,
                                      config.intersection_cost, config.builder == BvhBuilder::Sweep);
        builder.build(threads);
        emit_tree_parallel(arena.data(), builder.subtree_sizes(), refs.get(), n, others, threads, out);
    }
    if (!instances.empty()) split_instance_leaves(static_cast<uint32_t>(analytics.size()), out);

    format::BvhInfo& info = out.info;
    info.builder = kind;
    info.bin_count = config.builder == BvhBuilder::Sweep ? 0 : bins;
    info.max_leaf_size = leaf_size;
    info.depth = bvh_depth(out.nodes);
    info.traversal_cost = config.traversal_cost;
    info.intersection_cost = config.intersection_cost;
    info.triangle_refs = static_cast<uint32_t>(out.triangle_order.size());
    info.unique_triangles = static_cast<uint32_t>(triangles.size());
    info.build_seconds = std::chrono::duration<float>(std::chrono::steady_clock::now() - start).count();
    info.sah_cost = static_cast<float>(kiln::bvh_sah_cost(out.nodes, config.traversal_cost, config.intersection_cost));
    return Status::success();
}

Status add_bvh_epo(std::span<const format::TrianglePositions> triangles, uint32_t threads, BvhBuildResult& out) {
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    kiln::BvhEpo epo;
    KILN_TRY(kiln::compute_bvh_epo(out.nodes, triangles, out.triangle_order, out.info.traversal_cost,
                                   out.info.intersection_cost, threads, epo));
    out.info.epo_cost = static_cast<float>(epo.epo_cost);
    out.info.flags |= format::kBvhInfoHasEpo;
    return Status::success();
}

uint32_t bvh_depth(std::span<const format::BvhNode> nodes) {
    if (nodes.empty()) return 0;
    uint32_t deepest = 0;
    std::vector<std::pair<uint32_t, uint32_t>> stack{{0u, 0u}};
    size_t visited = 0;
    while (!stack.empty() && visited++ <= nodes.size()) {
        const auto [index, depth] = stack.back();
        stack.pop_back();
        deepest = std::max(deepest, depth);
        const BvhNode& n = nodes[index];
        if (n.count == 0 && size_t{n.first} + 1 < nodes.size()) {
            stack.push_back({n.first, depth + 1});
            stack.push_back({n.first + 1, depth + 1});
        }
    }
    return deepest;
}

} // namespace kiln::compiler
