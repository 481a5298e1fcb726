// Cellular Neugebauer printer model with Murray–Davies linearisation (docs/design.md
// §"Printer model").
//
// The grid of levels is not assumed: it is the largest product of per-dimension levels that
// the measurements cover completely (so the paper's 5^5 chart, FOGRA39's subsets and other
// characterisation targets all work). Linearisation ramps are the patches with a single
// non-zero colorant, grouped by γ.
#include <metamer/color/PrinterModel.h>

#include <metamer/color/ColorMath.h>
#include <metamer/core/Error.h>
#include <metamer/io/Cgats.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fmt/format.h>
#include <map>
#include <numeric>
#include <unordered_map>

namespace metamer {

namespace {

/// Tones are compared on a 1e-4 grid (CGATS files carry 0..100 with a few decimals).
int64_t quantise(double t) {
    return int64_t(std::llround(t * 10000.0));
}

/// A quantised tone (1e-4 units) as a percentage for messages: "0.17", "100".
std::string percent(int64_t q) {
    return fmt::format("{:.4g}", double(q) / 100.0);
}

using Key = std::array<int64_t, 5>;

struct KeyHash {
    size_t operator()(const Key& k) const {
        size_t h = 1469598103934665603ull;
        for (int64_t v : k)
            h = (h ^ size_t(v)) * 1099511628211ull;
        return h;
    }
};

Key keyOf(const Tone& t, int dims) {
    Key k{};
    for (int d = 0; d < dims; ++d)
        k[size_t(d)] = quantise(t[size_t(d)]);
    return k;
}

/// Averages of the patches measured at one tone (duplicates are averaged, not preferred).
struct NodeSum {
    glm::dvec3 xyz{0.0};
    double alpha = 0.0;
    int count = 0;
};

using PatchIndex = std::unordered_map<Key, NodeSum, KeyHash>;

PatchIndex indexPatches(const PatchSet& set, int dims) {
    PatchIndex index;
    for (const Patch& p : set.patches) {
        NodeSum& s = index[keyOf(p.tone, dims)];
        s.xyz += p.xyz;
        s.alpha += p.alpha;
        ++s.count;
    }
    return index;
}

/// Visits every node of the product of levels (the last dimension fastest).
template <typename F>
void forEachNode(const std::array<std::vector<double>, 5>& levels, int dims, F&& f) {
    std::array<int, 5> k{};
    size_t total = 1;
    for (int d = 0; d < dims; ++d)
        total *= levels[size_t(d)].size();
    for (size_t n = 0; n < total; ++n) {
        size_t r = n;
        for (int d = dims - 1; d >= 0; --d) {
            k[size_t(d)] = int(r % levels[size_t(d)].size());
            r /= levels[size_t(d)].size();
        }
        f(k);
    }
}

/// The largest complete grid: start from every value present per dimension and drop, one at
/// a time, the level whose slice of the grid is least covered by measurements (as a fraction,
/// so dimensions with many candidate values do not dominate), until every node is measured.
/// The end levels (the smallest and largest value) are never dropped.
///
/// The measured nodes of the current grid are counted from the distinct measured tones (a tone
/// is a node when each of its values is a level still kept), not by visiting the grid's nodes:
/// scattered data (`metamer chart --random`) start from a product of ~N⁵ candidate nodes, so a
/// walk over the grid would not end, while the tones are N. Each drop costs O(N · dims).
std::array<std::vector<double>, 5> detectLevels(const PatchSet& set, int dims,
                                                const PatchIndex& index) {
    std::array<std::vector<int64_t>, 5> values; // candidate values per dimension, sorted
    for (int d = 0; d < dims; ++d) {
        std::vector<int64_t>& q = values[size_t(d)];
        for (const Patch& p : set.patches)
            q.push_back(quantise(p.tone[size_t(d)]));
        std::sort(q.begin(), q.end());
        q.erase(std::unique(q.begin(), q.end()), q.end());
    }
    // Each distinct tone as its per-dimension value index.
    std::vector<std::array<uint32_t, 5>> tones;
    tones.reserve(index.size());
    for (const auto& entry : index) {
        std::array<uint32_t, 5> t{};
        for (int d = 0; d < dims; ++d) {
            const auto& q = values[size_t(d)];
            t[size_t(d)] =
                uint32_t(std::lower_bound(q.begin(), q.end(), entry.first[size_t(d)]) - q.begin());
        }
        tones.push_back(t);
    }
    static const char* names[] = {"C", "M", "Y", "K", "GAMMA"};
    for (int d = 0; d < dims; ++d)
        if (values[size_t(d)].size() < 2)
            throw InputError(set.source + ": every patch has " + names[d] + " " +
                             percent(values[size_t(d)].front()) +
                             "; the printer model needs at least two levels of each colorant" +
                             std::string(dims == 5 ? " and of GAMMA" : ""));
    std::array<std::vector<char>, 5> kept;
    std::array<size_t, 5> keptCount{};
    for (int d = 0; d < dims; ++d) {
        kept[size_t(d)].assign(values[size_t(d)].size(), 1);
        keptCount[size_t(d)] = values[size_t(d)].size();
    }
    std::array<std::vector<size_t>, 5> present;
    for (;;) {
        // Node counts in double: the product of candidate levels can pass 2⁶⁴.
        double total = 1.0;
        for (int d = 0; d < dims; ++d)
            total *= double(keptCount[size_t(d)]);
        for (int d = 0; d < dims; ++d)
            present[size_t(d)].assign(values[size_t(d)].size(), 0);
        size_t totalPresent = 0;
        for (const auto& t : tones) {
            bool node = true;
            for (int d = 0; d < dims && node; ++d)
                node = kept[size_t(d)][t[size_t(d)]] != 0;
            if (!node) continue;
            ++totalPresent;
            for (int d = 0; d < dims; ++d)
                ++present[size_t(d)][t[size_t(d)]];
        }
        if (double(totalPresent) == total) break;
        int bestD = -1;
        size_t bestK = 0;
        double bestCoverage = 2.0;
        for (int d = 0; d < dims; ++d) {
            const double sliceSize = total / double(keptCount[size_t(d)]);
            for (size_t k = 1; k + 1 < values[size_t(d)].size(); ++k) {
                if (!kept[size_t(d)][k]) continue;
                const double coverage = double(present[size_t(d)][k]) / sliceSize;
                if (coverage < bestCoverage) bestCoverage = coverage, bestD = d, bestK = k;
            }
        }
        if (bestD < 0) {
            std::string corners;
            for (int d = 0; d < dims; ++d)
                corners += std::string(d ? ", " : "") + names[d] + " " +
                           percent(values[size_t(d)].front()) + "/" +
                           percent(values[size_t(d)].back());
            throw InputError(
                set.source +
                ": the patches hold no complete grid of tonal levels; even the corners (" +
                corners + ") are not all measured (" + std::to_string(totalPresent) + " of " +
                std::to_string(size_t(total)) +
                "). The printer model needs measurements on a grid: every combination of a "
                "few levels per colorant" +
                std::string(dims == 5 ? " and GAMMA" : "") +
                ", at least 0 and 100 each, as the grid chart has (scattered patches, such as a "
                "random chart's, can check a profile but cannot build one)");
        }
        kept[size_t(bestD)][bestK] = 0;
        --keptCount[size_t(bestD)];
    }
    std::array<std::vector<double>, 5> levels;
    for (int d = 0; d < dims; ++d)
        for (size_t k = 0; k < values[size_t(d)].size(); ++k)
            if (kept[size_t(d)][k])
                levels[size_t(d)].push_back(double(values[size_t(d)][k]) / 10000.0);
    return levels;
}

double clamp01(double v) {
    return std::min(1.0, std::max(0.0, v));
}

glm::dvec3 powN(const glm::dvec3& v, double inv) {
    return {std::pow(std::max(0.0, v.x), inv), std::pow(std::max(0.0, v.y), inv),
            std::pow(std::max(0.0, v.z), inv)};
}

/// Index of the cell [levels[k], levels[k+1]] holding t.
size_t cellOf(const std::vector<double>& levels, double t) {
    const auto it = std::upper_bound(levels.begin(), levels.end(), t);
    size_t k = size_t(std::max<long>(0, long(it - levels.begin()) - 1));
    return std::min(k, levels.size() - 2);
}

} // namespace

PatchSet patchesFromCgats(const CgatsTable& table) {
    static const char* cmyk[] = {"CMYK_C", "CMYK_M", "CMYK_Y", "CMYK_K"};
    for (const char* f : cmyk)
        if (!table.has(f))
            throw InputError(table.source + ": no " + f +
                             " column (a CMYK characterisation "
                             "needs CMYK_C CMYK_M CMYK_Y CMYK_K)");
    const bool hasXyz = table.has("XYZ_X") && table.has("XYZ_Y") && table.has("XYZ_Z");
    const bool hasLab = table.has("LAB_L") && table.has("LAB_A") && table.has("LAB_B");
    if (!hasXyz && !hasLab)
        throw InputError(table.source + ": no measurements (needs XYZ_X XYZ_Y XYZ_Z or "
                                        "LAB_L LAB_A LAB_B columns)");
    PatchSet set;
    set.source = table.source;
    set.hasGamma = table.has("GAMMA");
    set.hasAlpha = table.has("ALPHA");
    const int idColumn = table.column("SAMPLE_ID");
    for (size_t r = 0; r < table.rows.size(); ++r) {
        Patch p;
        p.id = idColumn >= 0 ? table.rows[r][size_t(idColumn)] : std::to_string(r + 1);
        auto tone = [&](const char* field) {
            const double v = table.number(r, field);
            if (v < -1e-6 || v > 100.0 + 1e-6)
                throw InputError(table.source + ": sample " + p.id + ", field " + field + ": " +
                                 table.rows[r][size_t(table.column(field))] + " is outside 0..100");
            return clamp01(v / 100.0);
        };
        for (int h = 0; h < 4; ++h)
            p.tone[size_t(h)] = tone(cmyk[h]);
        if (set.hasGamma) p.tone[4] = tone("GAMMA");
        if (hasXyz)
            p.xyz = {table.number(r, "XYZ_X"), table.number(r, "XYZ_Y"), table.number(r, "XYZ_Z")};
        else
            p.xyz = labToXyz(
                {table.number(r, "LAB_L"), table.number(r, "LAB_A"), table.number(r, "LAB_B")});
        if (p.xyz.x < 0 || p.xyz.y < 0 || p.xyz.z < 0)
            throw InputError(table.source + ": sample " + p.id + ": negative XYZ");
        if (set.hasAlpha) {
            p.alpha = table.number(r, "ALPHA");
            if (p.alpha < 0.0 || p.alpha > 1.0)
                throw InputError(table.source + ": sample " + p.id + ": ALPHA " +
                                 std::to_string(p.alpha) + " is outside 0..1");
        }
        set.patches.push_back(std::move(p));
    }
    if (set.patches.empty()) throw InputError(table.source + ": no patches");
    return set;
}

size_t PrinterModel::nodeIndex(const std::array<int, 5>& k) const {
    size_t i = 0;
    for (int d = 0; d < mDims; ++d)
        i += size_t(k[size_t(d)]) * mStride[size_t(d)];
    return i;
}

void PrinterModel::buildLinearisation(const PatchSet& set) {
    const double inv = 1.0 / mN;
    for (int h = 0; h < 4; ++h) {
        // Ramp patches of colorant h: every other colorant at 0, grouped by γ.
        std::map<int64_t, std::map<int64_t, NodeSum>> byGamma;
        for (const Patch& p : set.patches) {
            bool ramp = true;
            for (int o = 0; o < 4; ++o)
                if (o != h && quantise(p.tone[size_t(o)]) != 0) ramp = false;
            if (!ramp) continue;
            const int64_t g = mDims == 5 ? quantise(p.tone[4]) : 0;
            NodeSum& s = byGamma[g][quantise(p.tone[size_t(h)])];
            s.xyz += p.xyz;
            ++s.count;
        }
        const int64_t top = quantise(mLevels[size_t(h)].back());
        std::vector<LinearisationRow>& rows = mLinearisation[size_t(h)];
        rows.clear();
        for (const auto& [g, ramp] : byGamma) {
            if (ramp.size() < 3 || !ramp.count(0) || !ramp.count(top)) continue;
            // Murray–Davies in X^{1/n}: the coverage that best explains the patch as a mix
            // of paper (W) and solid (H) at this γ, least squares over X, Y, Z.
            const NodeSum& w = ramp.at(0);
            const NodeSum& s = ramp.at(top);
            const glm::dvec3 xw = powN(w.xyz / double(w.count), inv);
            const glm::dvec3 xs = powN(s.xyz / double(s.count), inv);
            const glm::dvec3 span = xs - xw;
            const double norm = glm::dot(span, span);
            if (norm <= 1e-12) continue;
            LinearisationRow row;
            row.gamma = double(g) / 10000.0;
            double running = 0.0;
            for (const auto& [t, sum] : ramp) {
                if (t > top) break;
                const glm::dvec3 x = powN(sum.xyz / double(sum.count), inv);
                // Clamped and made non-decreasing, so cells stay ordered.
                running = std::max(running, clamp01(glm::dot(x - xw, span) / norm));
                row.tone.push_back(double(t) / 10000.0);
                row.coverage.push_back(t == top ? 1.0 : running);
            }
            rows.push_back(std::move(row));
        }
    }
    cacheLevelCoverage();
}

double PrinterModel::rowCoverage(const LinearisationRow& row, double t) const {
    const auto& x = row.tone;
    if (t <= x.front()) return row.coverage.front();
    if (t >= x.back()) return row.coverage.back();
    const size_t k = size_t(std::upper_bound(x.begin(), x.end(), t) - x.begin()) - 1;
    const double u = (t - x[k]) / (x[k + 1] - x[k]);
    return row.coverage[k] + u * (row.coverage[k + 1] - row.coverage[k]);
}

void PrinterModel::cacheLevelCoverage() {
    for (size_t h = 0; h < 4; ++h) {
        mLevelCoverage[h].clear();
        for (const LinearisationRow& row : mLinearisation[h]) {
            std::vector<double> c;
            for (double level : mLevels[h])
                c.push_back(rowCoverage(row, level));
            mLevelCoverage[h].push_back(std::move(c));
        }
    }
}

PrinterModel::GammaRows PrinterModel::gammaRows(int h, double gamma) const {
    const auto& rows = mLinearisation[size_t(h)];
    GammaRows r;
    if (rows.empty())
        r.mode = 0;
    else if (rows.size() == 1 || gamma <= rows.front().gamma)
        r.mode = 1;
    else if (gamma >= rows.back().gamma)
        r.mode = 1, r.k = rows.size() - 1;
    else {
        while (r.k + 2 < rows.size() && rows[r.k + 1].gamma <= gamma)
            ++r.k;
        r.u = (gamma - rows[r.k].gamma) / (rows[r.k + 1].gamma - rows[r.k].gamma);
    }
    return r;
}

double PrinterModel::coverageBetweenRows(int h, const GammaRows& r, double t, int level) const {
    const auto& rows = mLinearisation[size_t(h)];
    auto one = [&](size_t k) {
        return level >= 0 ? mLevelCoverage[size_t(h)][k][size_t(level)] : rowCoverage(rows[k], t);
    };
    if (r.mode == 0) return t;
    if (r.mode == 1) return one(r.k);
    return (1.0 - r.u) * one(r.k) + r.u * one(r.k + 1);
}

double PrinterModel::effectiveCoverage(int h, double t, double gamma) const {
    return coverageBetweenRows(h, gammaRows(h, gamma), t, -1);
}

PrinterModel PrinterModel::fitWithLevels(const PatchSet& set,
                                         const std::array<std::vector<double>, 5>& levels, int dims,
                                         double n) {
    PrinterModel m;
    m.mDims = dims;
    m.mHasAlpha = set.hasAlpha;
    m.mN = n;
    m.mLevels = levels;
    size_t stride = 1;
    for (int d = dims - 1; d >= 0; --d) {
        m.mStride[size_t(d)] = stride;
        stride *= levels[size_t(d)].size();
    }
    const PatchIndex index = indexPatches(set, dims);
    m.mNodes.assign(stride, {0, 0, 0, 0});
    const double inv = 1.0 / n;
    forEachNode(levels, dims, [&](const std::array<int, 5>& k) {
        Key key{};
        for (int d = 0; d < dims; ++d)
            key[size_t(d)] = quantise(levels[size_t(d)][size_t(k[size_t(d)])]);
        const NodeSum& s = index.at(key);
        const glm::dvec3 x = powN(s.xyz / double(s.count), inv);
        m.mNodes[m.nodeIndex(k)] = {x.x, x.y, x.z, s.alpha / double(s.count)};
    });
    m.buildLinearisation(set);
    return m;
}

void PrinterModel::predict(const Tone& toneIn, glm::dvec3& xyz, double& alpha) const {
    Tone tone;
    for (size_t d = 0; d < 5; ++d)
        tone[d] = clamp01(toneIn[d]);
    const double gamma = mDims == 5 ? tone[4] : 0.0;
    std::array<int, 5> base{};
    std::array<double, 5> u{};
    for (int d = 0; d < mDims; ++d) {
        const auto& L = mLevels[size_t(d)];
        const size_t k = cellOf(L, tone[size_t(d)]);
        base[size_t(d)] = int(k);
        const double nominal = (tone[size_t(d)] - L[k]) / (L[k + 1] - L[k]);
        if (d == 4) {
            u[4] = clamp01(nominal);
            continue;
        }
        // Cell coordinate in effective coverage (docs/design.md §"Printer model"), so the ramps are
        // reproduced. The γ rows found once for the three coverages.
        const GammaRows rows = gammaRows(d, gamma);
        const double a0 = coverageBetweenRows(d, rows, L[k], int(k));
        const double a1 = coverageBetweenRows(d, rows, L[k + 1], int(k + 1));
        const double e = coverageBetweenRows(d, rows, tone[size_t(d)], -1);
        u[size_t(d)] = a1 - a0 > 1e-9 ? clamp01((e - a0) / (a1 - a0)) : clamp01(nominal);
    }
    // Vertex v of the cell (bit d: the upper level in dimension d) has the weight
    // ∏_d (u_d or 1 − u_d), multiplied in the order d = 0, 1, …: built as a tree of prefix
    // products, the same multiplications per vertex as one product at a time.
    std::array<double, 32> weight;
    std::array<size_t, 32> offset;
    weight[0] = 1.0;
    offset[0] = 0;
    for (int d = 0; d < mDims; ++d) {
        const size_t half = size_t(1) << d;
        for (size_t j = 0; j < half; ++j) {
            weight[j | half] = weight[j] * u[size_t(d)];
            offset[j | half] = offset[j] + mStride[size_t(d)];
            weight[j] = weight[j] * (1.0 - u[size_t(d)]);
        }
    }
    std::array<double, 4> acc{0, 0, 0, 0};
    const size_t baseIndex = nodeIndex(base);
    for (size_t v = 0; v < (size_t(1) << mDims); ++v) {
        const double w = weight[v];
        if (w == 0.0) continue;
        const auto& node = mNodes[baseIndex + offset[v]];
        for (size_t c = 0; c < 4; ++c)
            acc[c] += w * node[c];
    }
    xyz = {std::pow(std::max(0.0, acc[0]), mN), std::pow(std::max(0.0, acc[1]), mN),
           std::pow(std::max(0.0, acc[2]), mN)};
    alpha = mHasAlpha ? acc[3] : 0.0;
}

glm::dvec3 PrinterModel::xyz(const Tone& tone) const {
    glm::dvec3 x;
    double a;
    predict(tone, x, a);
    return x;
}

PrinterModel PrinterModel::fit(const PatchSet& set, const Options& options) {
    const int dims = set.hasGamma ? 5 : 4;
    const PatchIndex index = indexPatches(set, dims);
    const auto levels = detectLevels(set, dims, index);
    if (options.yuleNielsen > 0.0) return fitWithLevels(set, levels, dims, options.yuleNielsen);

    // Fit n by hold-out: a model on every other level predicts the patches it has not seen.
    std::array<std::vector<double>, 5> coarse;
    bool reduced = false;
    for (int d = 0; d < dims; ++d) {
        const auto& L = levels[size_t(d)];
        for (size_t k = 0; k < L.size(); k += 2)
            coarse[size_t(d)].push_back(L[k]);
        if (coarse[size_t(d)].back() != L.back()) coarse[size_t(d)].push_back(L.back());
        reduced = reduced || coarse[size_t(d)].size() < L.size();
    }
    if (!reduced) return fitWithLevels(set, levels, dims, 1.0);
    std::vector<const Patch*> held;
    for (const Patch& p : set.patches) {
        bool onCoarse = true;
        for (int d = 0; d < dims; ++d) {
            const auto& C = coarse[size_t(d)];
            const int64_t q = quantise(p.tone[size_t(d)]);
            onCoarse = onCoarse &&
                       std::any_of(C.begin(), C.end(), [&](double c) { return quantise(c) == q; });
        }
        if (!onCoarse) held.push_back(&p);
    }
    auto error = [&](double n) {
        const PrinterModel m = fitWithLevels(set, coarse, dims, n);
        double sum = 0.0;
        for (const Patch* p : held)
            sum += deltaE2000(xyzToLab(m.xyz(p->tone)), xyzToLab(p->xyz));
        return sum / double(held.size());
    };
    // Coarse scan, then golden-section refinement around the best (the error is smooth in n).
    double best = 1.0, bestError = error(1.0);
    for (double n = 1.5; n <= 10.0 + 1e-9; n += 0.5) {
        const double e = error(n);
        if (e < bestError) bestError = e, best = n;
    }
    double lo = std::max(1.0, best - 0.5), hi = best + 0.5;
    const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
    double e1 = error(x1), e2 = error(x2);
    for (int i = 0; i < 20; ++i) {
        if (e1 < e2) {
            hi = x2, x2 = x1, e2 = e1;
            x1 = hi - phi * (hi - lo), e1 = error(x1);
        } else {
            lo = x1, x1 = x2, e1 = e2;
            x2 = lo + phi * (hi - lo), e2 = error(x2);
        }
    }
    const double n = e1 < e2 ? x1 : x2;
    return fitWithLevels(set, levels, dims, std::min(e1, e2) < bestError ? n : best);
}

nlohmann::json PrinterModel::toJson() const {
    nlohmann::json j;
    j["dims"] = mDims;
    j["has_alpha"] = mHasAlpha;
    j["yule_nielsen"] = mN;
    j["levels"] = nlohmann::json::array();
    for (int d = 0; d < mDims; ++d)
        j["levels"].push_back(mLevels[size_t(d)]);
    std::vector<double> nodes;
    nodes.reserve(mNodes.size() * 4);
    for (const auto& n : mNodes)
        nodes.insert(nodes.end(), n.begin(), n.end());
    j["nodes"] = nodes;
    j["linearisation"] = nlohmann::json::array();
    for (const auto& rows : mLinearisation) {
        nlohmann::json jr = nlohmann::json::array();
        for (const auto& r : rows)
            jr.push_back({{"gamma", r.gamma}, {"tone", r.tone}, {"coverage", r.coverage}});
        j["linearisation"].push_back(jr);
    }
    return j;
}

PrinterModel PrinterModel::fromJson(const nlohmann::json& j) {
    PrinterModel m;
    try {
        m.mDims = j.at("dims").get<int>();
        if (m.mDims != 4 && m.mDims != 5) throw Error("dims must be 4 or 5");
        m.mHasAlpha = j.at("has_alpha").get<bool>();
        m.mN = j.at("yule_nielsen").get<double>();
        size_t stride = 1;
        for (int d = 0; d < m.mDims; ++d)
            m.mLevels[size_t(d)] = j.at("levels").at(size_t(d)).get<std::vector<double>>();
        for (int d = m.mDims - 1; d >= 0; --d) {
            if (m.mLevels[size_t(d)].size() < 2) throw Error("fewer than 2 levels");
            m.mStride[size_t(d)] = stride;
            stride *= m.mLevels[size_t(d)].size();
        }
        const auto nodes = j.at("nodes").get<std::vector<double>>();
        if (nodes.size() != stride * 4) throw Error("node count does not match the levels");
        m.mNodes.resize(stride);
        for (size_t i = 0; i < stride; ++i)
            for (size_t c = 0; c < 4; ++c)
                m.mNodes[i][c] = nodes[i * 4 + c];
        for (size_t h = 0; h < 4; ++h)
            for (const auto& r : j.at("linearisation").at(h)) {
                LinearisationRow row;
                row.gamma = r.at("gamma").get<double>();
                row.tone = r.at("tone").get<std::vector<double>>();
                row.coverage = r.at("coverage").get<std::vector<double>>();
                if (row.tone.size() < 2 || row.tone.size() != row.coverage.size())
                    throw Error("bad linearisation row");
                m.mLinearisation[h].push_back(std::move(row));
            }
        m.cacheLevelCoverage();
    } catch (const nlohmann::json::exception& e) {
        throw InputError(std::string("printer model: ") + e.what());
    } catch (const Error& e) {
        throw InputError(std::string("printer model: ") + e.what());
    }
    return m;
}

} // namespace metamer
