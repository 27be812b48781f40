#include "compiler/bvh_wide.h"

#include "runtime/core/traverse_wide.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace kiln::compiler {

namespace {

using format::BvhNode;
using format::WideBvhNode;

constexpr uint32_t kWidth = format::kWideBvhWidth;

float area(const BvhNode& n) {
    const float dx = n.bounds_max[0] - n.bounds_min[0];
    const float dy = n.bounds_max[1] - n.bounds_min[1];
    const float dz = n.bounds_max[2] - n.bounds_min[2];
    return 2.0f * (dx * dy + dy * dz + dz * dx);
}

bool is_leaf(const BvhNode& n) { return n.count != 0; }
uint32_t leaf_count(const BvhNode& n) { return n.count & format::kLeafCountMask; }
/// A leaf's primitive kind: 0 triangles, 1 analytic primitives, 2 instances.
uint32_t leaf_kind(const BvhNode& n) {
    return (n.count & format::kLeafAnalyticBit) != 0 ? 1u : (n.count & format::kLeafInstanceBit) != 0 ? 2u : 0u;
}
constexpr uint32_t kKindBaseBit[3] = {0u, format::kWideLeafAnalyticBit, format::kWideLeafInstanceBit};

/// Smallest exponent whose 255 steps from `lo` reach `hi` in float (as traversal decodes).
int8_t axis_exponent(float lo, float hi) {
    int e = -126;
    const float extent = hi - lo;
    if (extent > 0.0f) e = std::clamp(static_cast<int>(std::ceil(std::log2(extent / 255.0f))), -126, 127);
    while (e < 127 && wide_decode(lo, wide_scale(static_cast<int8_t>(e)), 255) < hi) ++e;
    while (e > -126 && wide_decode(lo, wide_scale(static_cast<int8_t>(e - 1)), 255) >= hi) --e;
    return static_cast<int8_t>(e);
}

/// Outward-rounded quantization of [lo, hi] in the frame (p, s): decode(q_lo) <= lo, decode(q_hi) >= hi.
void quantize(float p, float s, float lo, float hi, uint8_t& q_lo, uint8_t& q_hi) {
    int a = std::clamp(static_cast<int>(std::floor((lo - p) / s)), 0, 255);
    while (a > 0 && wide_decode(p, s, static_cast<uint8_t>(a)) > lo) --a;
    while (a < 255 && wide_decode(p, s, static_cast<uint8_t>(a + 1)) <= lo) ++a;
    int b = std::clamp(static_cast<int>(std::ceil((hi - p) / s)), 0, 255);
    while (b < 255 && wide_decode(p, s, static_cast<uint8_t>(b)) < hi) ++b;
    while (b > a && wide_decode(p, s, static_cast<uint8_t>(b - 1)) >= hi) --b;
    q_lo = static_cast<uint8_t>(a);
    q_hi = static_cast<uint8_t>(std::max(a, b));
}

class Collapser {
  public:
    Collapser(std::span<const BvhNode> nodes, const WideBvhConfig& config, WideBvhResult& out)
        : bin_(nodes), config_(config), out_(out) {}

    Status run() {
        for (size_t i = 0; i < bin_.size(); ++i) {
            if (i == 1) continue;
            const BvhNode& n = bin_[i];
            if (is_leaf(n) && leaf_count(n) > format::kWideMaxLeafPrimitives) {
                return Status::error("wide BVH: a leaf holds " + std::to_string(leaf_count(n)) +
                                     " primitives, more than " + std::to_string(format::kWideMaxLeafPrimitives) +
                                     " (use --max-leaf <= 7 or --no-wide-bvh)");
            }
            if (!is_leaf(n) && (n.first <= i || n.first + 1 >= bin_.size())) {
                return Status::error("wide BVH: binary node " + std::to_string(i) + " has children out of order");
            }
        }
        if (config_.collapse == WideCollapse::Sah) solve();
        root_area_ = area(bin_[0]);
        out_.nodes.assign(1, WideBvhNode{});
        if (is_leaf(bin_[0])) {
            sah_ = root_area_ * config_.intersection_cost * static_cast<float>(leaf_count(bin_[0]));
            emit(0, {0u}, 0);
        } else {
            sah_ = root_area_ * config_.traversal_cost;
            emit(0, expand(0), 0);
        }
        if (!error_.empty()) return Status::error(error_);
        out_.sah_cost = root_area_ > 0.0f ? sah_ / root_area_ : 0.0f;
        return Status::success();
    }

  private:
    float& cost(uint32_t n, uint32_t i) { return cost_[size_t{n} * kWidth + (i - 1)]; }
    int8_t& choice(uint32_t n, uint32_t i) { return choice_[size_t{n} * kWidth + (i - 1)]; }

    /// The dynamic program of Ylitie et al.: cost(n, i) is the least SAH cost of covering n's
    /// subtree with at most i wide-node children; choice says how (1: n itself, its split for
    /// 8 children; i > 1: -1 = use i - 1, k = k to the left child and i - k to the right).
    void solve() {
        cost_.assign(bin_.size() * kWidth, 0.0f);
        choice_.assign(bin_.size() * kWidth, 0);
        for (size_t idx = bin_.size(); idx-- > 0;) {
            if (idx == 1) continue;
            const uint32_t n = static_cast<uint32_t>(idx);
            const BvhNode& b = bin_[n];
            if (is_leaf(b)) {
                const float c = area(b) * config_.intersection_cost * static_cast<float>(leaf_count(b));
                for (uint32_t i = 1; i <= kWidth; ++i) cost(n, i) = c;
                continue;
            }
            float dist[kWidth + 1];
            int8_t split[kWidth + 1];
            for (uint32_t j = 2; j <= kWidth; ++j) {
                dist[j] = INFINITY;
                split[j] = 1;
                for (uint32_t k = 1; k < j; ++k) {
                    const float c = cost(b.first, k) + cost(b.first + 1, j - k);
                    if (c < dist[j]) {
                        dist[j] = c;
                        split[j] = static_cast<int8_t>(k);
                    }
                }
            }
            cost(n, 1) = area(b) * config_.traversal_cost + dist[kWidth];
            choice(n, 1) = split[kWidth];
            for (uint32_t i = 2; i <= kWidth; ++i) {
                if (dist[i] < cost(n, i - 1)) {
                    cost(n, i) = dist[i];
                    choice(n, i) = split[i];
                } else {
                    cost(n, i) = cost(n, i - 1);
                    choice(n, i) = -1;
                }
            }
        }
    }

    void collect(uint32_t n, uint32_t i, std::vector<uint32_t>& children) {
        if (is_leaf(bin_[n]) || i == 1) {
            children.push_back(n);
            return;
        }
        const int8_t c = choice(n, i);
        if (c < 0) {
            collect(n, i - 1, children);
            return;
        }
        collect(bin_[n].first, static_cast<uint32_t>(c), children);
        collect(bin_[n].first + 1, i - static_cast<uint32_t>(c), children);
    }

    /// The binary nodes that become the children of the wide node made from interior node n.
    std::vector<uint32_t> expand(uint32_t n) {
        std::vector<uint32_t> children;
        if (config_.collapse == WideCollapse::Sah) {
            const uint32_t k = static_cast<uint32_t>(choice(n, 1));
            collect(bin_[n].first, k, children);
            collect(bin_[n].first + 1, kWidth - k, children);
            return children;
        }
        children = {bin_[n].first, bin_[n].first + 1};
        while (children.size() < kWidth) {
            int best = -1;
            for (size_t c = 0; c < children.size(); ++c) {
                const BvhNode& b = bin_[children[c]];
                if (!is_leaf(b) && (best < 0 || area(b) > area(bin_[children[static_cast<size_t>(best)]]))) {
                    best = static_cast<int>(c);
                }
            }
            if (best < 0) break;
            const uint32_t open = children[static_cast<size_t>(best)];
            children[static_cast<size_t>(best)] = bin_[open].first;
            children.push_back(bin_[open].first + 1);
        }
        return children;
    }

    /// Fills out_.nodes[index] from the binary `children` (a wrapper when the one child is a leaf
    /// and index is not the root of an interior node) and recurses into its interior children.
    void emit(uint32_t index, const std::vector<uint32_t>& children, uint32_t depth) {
        if (!error_.empty()) return;
        if (depth > format::kMaxBvhDepth) {
            error_ = "wide BVH: deeper than kMaxBvhDepth";
            return;
        }
        out_.depth = std::max(out_.depth, depth);
        const size_t count = children.size();
        float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (uint32_t c : children) {
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], bin_[c].bounds_min[k]);
                hi[k] = std::max(hi[k], bin_[c].bounds_max[k]);
            }
        }
        // Slots by direction: slot s takes the child farthest along D_s (axis k: +1 when bit k of
        // s is set, else -1), greedily by score.
        std::array<int, kWidth> slot_child;
        slot_child.fill(-1);
        {
            struct Pair {
                float score;
                uint32_t child, slot;
            };
            std::vector<Pair> pairs;
            for (size_t c = 0; c < count; ++c) {
                const BvhNode& b = bin_[children[c]];
                for (uint32_t s = 0; s < kWidth; ++s) {
                    float score = 0.0f;
                    for (int k = 0; k < 3; ++k) {
                        const float d = 0.5f * (b.bounds_min[k] + b.bounds_max[k]) - 0.5f * (lo[k] + hi[k]);
                        score += (s >> k & 1u) != 0 ? d : -d;
                    }
                    pairs.push_back({score, static_cast<uint32_t>(c), s});
                }
            }
            std::stable_sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.score > b.score; });
            std::vector<bool> placed(count, false);
            for (const Pair& p : pairs) {
                const size_t c = p.child;
                const uint32_t s = p.slot;
                if (placed[c] || slot_child[s] >= 0) continue;
                placed[c] = true;
                slot_child[s] = static_cast<int>(c);
            }
        }
        // Leaf children sharing the node's primitive base: the majority kind, the largest set of
        // them inside one 32-primitive window; the others get a wrapper node each.
        std::array<bool, kWidth> wrap{};
        uint32_t base = 0;
        uint32_t kind = 0;
        {
            std::array<std::vector<uint32_t>, 3> of_kind;
            for (uint32_t s = 0; s < kWidth; ++s) {
                if (slot_child[s] < 0) continue;
                const BvhNode& b = bin_[children[static_cast<size_t>(slot_child[s])]];
                if (is_leaf(b)) of_kind[leaf_kind(b)].push_back(s);
            }
            for (uint32_t k = 1; k < 3; ++k)
                if (of_kind[k].size() > of_kind[kind].size()) kind = k;
            std::vector<uint32_t>& kept = of_kind[kind];
            for (uint32_t k = 0; k < 3; ++k)
                if (k != kind)
                    for (uint32_t s : of_kind[k]) wrap[s] = true;
            auto first_of = [&](uint32_t s) { return bin_[children[static_cast<size_t>(slot_child[s])]].first; };
            std::sort(kept.begin(), kept.end(), [&](uint32_t a, uint32_t b) { return first_of(a) < first_of(b); });
            size_t best_start = 0, best_len = 0;
            for (size_t i = 0, j = 0; i < kept.size(); ++i) {
                j = std::max(j, i);
                while (j < kept.size()) {
                    const BvhNode& b = bin_[children[static_cast<size_t>(slot_child[kept[j]])]];
                    if (uint64_t{b.first} + leaf_count(b) > uint64_t{first_of(kept[i])} + format::kWidePrimitiveWindow) break;
                    ++j;
                }
                if (j - i > best_len) {
                    best_len = j - i;
                    best_start = i;
                }
            }
            for (size_t i = 0; i < kept.size(); ++i) {
                if (i < best_start || i >= best_start + best_len) wrap[kept[i]] = true;
            }
            if (best_len > 0) base = first_of(kept[best_start]);
        }
        // A wrapper (one leaf child) always keeps it.
        const bool wrapper = count == 1;
        WideBvhNode node{};
        float scale[3];
        for (int k = 0; k < 3; ++k) {
            node.origin[k] = lo[k];
            node.exponent[k] = axis_exponent(lo[k], hi[k]);
            scale[k] = wide_scale(node.exponent[k]);
        }
        uint8_t* qlo[3] = {node.q_lo_x, node.q_lo_y, node.q_lo_z};
        uint8_t* qhi[3] = {node.q_hi_x, node.q_hi_y, node.q_hi_z};
        std::vector<std::pair<uint32_t, bool>> interior; // binary node, wrapped leaf
        for (uint32_t s = 0; s < kWidth; ++s) {
            if (slot_child[s] < 0) continue;
            const uint32_t c = children[static_cast<size_t>(slot_child[s])];
            const BvhNode& b = bin_[c];
            for (int k = 0; k < 3; ++k) quantize(lo[k], scale[k], b.bounds_min[k], b.bounds_max[k], qlo[k][s], qhi[k][s]);
            if (is_leaf(b) && (wrapper || !wrap[s])) {
                node.meta[s] = static_cast<uint8_t>(leaf_count(b) << 5 | (b.first - base));
                ++out_.leaves;
                if (!wrapper) sah_ += area(b) * config_.intersection_cost * static_cast<float>(leaf_count(b));
                continue;
            }
            node.imask = static_cast<uint8_t>(node.imask | (1u << s));
            node.meta[s] = static_cast<uint8_t>(0x20u | (24u + s));
            interior.push_back({c, is_leaf(b)});
        }
        node.primitive_base = base | kKindBaseBit[kind];
        node.child_base = interior.empty() ? 0u : static_cast<uint32_t>(out_.nodes.size());
        out_.nodes.resize(out_.nodes.size() + interior.size());
        out_.nodes[index] = node;
        for (size_t r = 0; r < interior.size(); ++r) {
            const uint32_t child_index = node.child_base + static_cast<uint32_t>(r);
            const uint32_t c = interior[r].first;
            if (interior[r].second) {
                ++out_.wrapper_nodes;
                sah_ += area(bin_[c]) * config_.intersection_cost * static_cast<float>(leaf_count(bin_[c]));
                emit(child_index, {c}, depth + 1);
            } else {
                sah_ += area(bin_[c]) * config_.traversal_cost;
                emit(child_index, expand(c), depth + 1);
            }
        }
    }

    std::span<const BvhNode> bin_;
    const WideBvhConfig& config_;
    WideBvhResult& out_;
    std::vector<float> cost_;
    std::vector<int8_t> choice_;
    float root_area_ = 0.0f;
    float sah_ = 0.0f;
    std::string error_;
};

} // namespace

Status build_wide_bvh(std::span<const format::BvhNode> binary, const WideBvhConfig& config, WideBvhResult& out) {
    out = WideBvhResult{};
    if (binary.empty()) return Status::error("wide BVH: empty binary tree");
    Collapser collapser(binary, config, out);
    return collapser.run();
}

void wide_slot_box(const format::WideBvhNode& node, uint32_t slot, float lo[3], float hi[3]) {
    wide_child_box(node, slot, lo, hi);
}

} // namespace kiln::compiler
