// The LUT applier. The DeviceLink's 16-bit nodes are kept as floats; each input is quantised
// to 16 bits as lcms2 does (round half up, clamp), α put through the link's α input curve as
// lcms2 evaluates it (a table made by lcms2), the cell and fraction found in lcms2's 16.16
// fixed point, and the 4-D table interpolated like lcms2's Eval4Inputs: tetrahedral in the last
// three inputs (a, b, α) on the two L slices, then linear in L. lcms2 rounds its intermediate
// results to 16 bits; we do not, so the two differ by at most about one 16-bit step.
#include <metamer/color/Separator.h>

#include <metamer/color/Profile.h>
#include <metamer/core/Error.h>

#include <lcms2.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace metamer {

struct Separator::Impl {
    /// One node of an L cell: the 5 outputs of L node l in lanes 0–4 and of L node l + 1 in
    /// lanes 8–12 (0..1; the other lanes 0), one 64-byte cache line. A lookup reads 4 of them.
    struct alignas(64) Node {
        float v[16];
    };
    int n = 0;
    std::vector<Node> nodes; // by L cell l (0..n−2), then a, b, α
    size_t stride[4]{};      // in nodes
    std::string source, description;
    cmsContext context = nullptr;
    cmsHTRANSFORM srgbToLab = nullptr;
    /// The α input curve evaluated by lcms2 at every 16-bit α (empty: identity), so the CLUT
    /// position of an α is lcms2's own, rounding included: in the top α cell (one 8-bit step
    /// wide) one 16-bit step of α moves the position by 1/257 of the cell.
    std::vector<uint16_t> alphaCurve;

    explicit Impl(const DeviceLink& link) {
        n = link.gridSize;
        const size_t plane = size_t(n) * n * n; // nodes per L plane
        nodes.assign(size_t(n - 1) * plane, Node{});
        for (size_t l = 0; l + 1 < size_t(n); ++l)
            for (size_t r = 0; r < plane; ++r)
                for (size_t s = 0; s < 2; ++s)
                    for (size_t o = 0; o < 5; ++o)
                        nodes[l * plane + r].v[s * 8 + o] =
                            float(link.table[((l + s) * plane + r) * 5 + o]) / 65535.0f;
        stride[3] = 1;
        for (int d = 2; d >= 0; --d)
            stride[d] = stride[d + 1] * size_t(n);
        description = link.description;
        context = cmsCreateContext(nullptr, nullptr);
        cmsHPROFILE srgb = cmsCreate_sRGBProfileTHR(context);
        cmsHPROFILE lab = cmsCreateLab4ProfileTHR(context, nullptr);
        // NOCACHE: the transform is shared by threads.
        srgbToLab = cmsCreateTransformTHR(context, srgb, TYPE_RGBA_FLT, lab, TYPE_Lab_FLT,
                                          INTENT_RELATIVE_COLORIMETRIC, cmsFLAGS_NOCACHE);
        cmsCloseProfile(srgb);
        cmsCloseProfile(lab);
        if (!srgbToLab) throw Error("lcms2 cannot build the sRGB → Lab transform");
        if (!link.alphaCurve.empty()) {
            cmsToneCurve* curve = cmsBuildTabulatedToneCurve16(
                context, cmsUInt32Number(link.alphaCurve.size()), link.alphaCurve.data());
            if (!curve) throw Error("lcms2 cannot build the alpha input curve");
            alphaCurve.resize(65536);
            for (uint32_t q = 0; q < 65536; ++q)
                alphaCurve[q] = cmsEvalToneCurve16(curve, cmsUInt16Number(q));
            cmsFreeToneCurve(curve);
        }
    }
    ~Impl() {
        if (srgbToLab) cmsDeleteTransform(srgbToLab);
        if (context) cmsDeleteContext(context);
    }

    /// 16-bit quantisation of an encoded input (round half up, clamp), then its cell and
    /// fraction in lcms2's 16.16 fixed point (q·(n−1) spread over 0..65535), so cells and
    /// fractions are lcms2's own.
    void locate(float v, int& cell, float& frac, bool& top, bool alpha = false) const {
        const float scaled = v * 65535.0f + 0.5f;
        int q = !(scaled > 0.0f) ? 0 : scaled >= 65535.0f ? 65535 : int(scaled);
        if (alpha && !alphaCurve.empty()) q = alphaCurve[size_t(q)];
        const int a = q * (n - 1);
        const int fixed = a + (a + 0x7fff) / 0xffff;
        cell = fixed >> 16;
        frac = float(fixed & 0xffff) * (1.0f / 65536.0f);
        top = q == 65535; // lcms does not step past the last node
    }

    void apply(const glm::vec4& labAlpha, ToneValues& out) const {
        const float enc[4] = {labAlpha.x * 0.01f, (labAlpha.y + 128.0f) * (1.0f / 255.0f),
                              (labAlpha.z + 128.0f) * (1.0f / 255.0f), labAlpha.w};
        int c[4];
        float f[4];
        bool top[4];
        for (int d = 0; d < 4; ++d)
            locate(enc[d], c[d], f[d], top[d], d == 3);
        const size_t X0 = size_t(c[1]) * stride[1], X1 = X0 + (top[1] ? 0 : stride[1]);
        const size_t Y0 = size_t(c[2]) * stride[2], Y1 = Y0 + (top[2] ? 0 : stride[2]);
        const size_t Z0 = size_t(c[3]) * stride[3], Z1 = Z0 + (top[3] ? 0 : stride[3]);
        const float rx = f[1], ry = f[2], rz = f[3];
        // The tetrahedron of (rx, ry, rz): the path of corners from (0,0,0) to (1,1,1) along
        // the axes by falling fraction. Branch-free (random inputs mispredict a 6-way branch):
        // g counts the axes each one beats (ties go to x, then y; with equal fractions every
        // path gives the same value), so the first step is the axis with g = 2, then g = 1.
        const size_t dx = X1 - X0, dy = Y1 - Y0, dz = Z1 - Z0;
        const int gx = int(rx >= ry) + int(rx >= rz);
        const int gy = int(ry > rx) + int(ry >= rz);
        const int gz = int(rz > rx) + int(rz > ry);
        const size_t p0 = X0 + Y0 + Z0, p3 = X1 + Y1 + Z1;
        const size_t p1 = p0 + dx * size_t(gx == 2) + dy * size_t(gy == 2) + dz * size_t(gz == 2);
        const size_t p2 = p1 + dx * size_t(gx == 1) + dy * size_t(gy == 1) + dz * size_t(gz == 1);
        const float w1 = std::max(rx, std::max(ry, rz)), w3 = std::min(rx, std::min(ry, rz));
        const float w2 = rx + ry + rz - w1 - w3;
        // The last L node is the far side of the last cell (lcms2 stays on it; so do we, at
        // fraction 1).
        const bool lastL = c[0] >= n - 1;
        const Node* cell = nodes.data() + size_t(lastL ? n - 2 : c[0]) * stride[0];
        const float rk = lastL ? 1.0f : f[0];
        const float* n0 = cell[p0].v;
        const float* n1 = cell[p1].v;
        const float* n2 = cell[p2].v;
        const float* n3 = cell[p3].v;
        // v = n0 + w1·(n1 − n0) + w2·(n2 − n1) + w3·(n3 − n2), then lerp in L and clamp. The
        // SSE and the scalar code do the same IEEE operations in the same order (no FMA), so
        // they give the same floats.
#if defined(__SSE2__)
        const __m128 W1 = _mm_set1_ps(w1), W2 = _mm_set1_ps(w2), W3 = _mm_set1_ps(w3);
        __m128 v[4];
        for (int k = 0; k < 4; ++k) {
            const __m128 a0 = _mm_load_ps(n0 + 4 * k), a1 = _mm_load_ps(n1 + 4 * k);
            const __m128 a2 = _mm_load_ps(n2 + 4 * k), a3 = _mm_load_ps(n3 + 4 * k);
            __m128 t = _mm_add_ps(a0, _mm_mul_ps(W1, _mm_sub_ps(a1, a0)));
            t = _mm_add_ps(t, _mm_mul_ps(W2, _mm_sub_ps(a2, a1)));
            v[k] = _mm_add_ps(t, _mm_mul_ps(W3, _mm_sub_ps(a3, a2)));
        }
        const __m128 RK = _mm_set1_ps(rk), zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
        const __m128 lo = _mm_add_ps(v[0], _mm_mul_ps(RK, _mm_sub_ps(v[2], v[0])));
        const __m128 hi = _mm_add_ps(v[1], _mm_mul_ps(RK, _mm_sub_ps(v[3], v[1])));
        _mm_storeu_ps(out.data(), _mm_max_ps(_mm_min_ps(lo, one), zero));
        out[4] = _mm_cvtss_f32(_mm_max_ss(_mm_min_ss(hi, one), zero));
#else
        float v[16];
        for (size_t j = 0; j < 16; ++j) {
            float t = n0[j] + w1 * (n1[j] - n0[j]);
            t = t + w2 * (n2[j] - n1[j]);
            v[j] = t + w3 * (n3[j] - n2[j]);
        }
        for (size_t o = 0; o < 5; ++o) {
            const float x = v[o] + rk * (v[8 + o] - v[o]);
            out[o] = x < 0.0f ? 0.0f : x > 1.0f ? 1.0f : x;
        }
#endif
    }
};

namespace {

constexpr size_t kChunk = 4096;

template <typename F> void forChunks(size_t n, F&& f) {
    if (n <= kChunk) {
        f(size_t(0), n);
        return;
    }
    tbb::parallel_for(size_t(0), (n + kChunk - 1) / kChunk,
                      [&](size_t c) { f(c * kChunk, std::min(n, (c + 1) * kChunk)); });
}

} // namespace

Separator::Separator(const std::string& profilePath) {
    if (profilePath.empty()) {
        const auto& bytes = defaultProfileBytes();
        mImpl = std::make_unique<Impl>(
            readDeviceLink(std::vector<uint8_t>(bytes.begin(), bytes.end()), "default profile"));
        mImpl->source = "default";
    } else {
        mImpl = std::make_unique<Impl>(readDeviceLink(profilePath));
        mImpl->source = profilePath;
    }
}

Separator::Separator(const DeviceLink& link) : mImpl(std::make_unique<Impl>(link)) {
    mImpl->source = "(in memory)";
}

Separator::~Separator() = default;
Separator::Separator(Separator&&) noexcept = default;
Separator& Separator::operator=(Separator&&) noexcept = default;

void Separator::labAlphaToTone(const glm::vec4* labAlpha, size_t n, ToneValues* tone) const {
    forChunks(n, [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i)
            mImpl->apply(labAlpha[i], tone[i]);
    });
}

void Separator::rgbToLab(const glm::vec4* rgba, size_t n, glm::vec4* lab) const {
    forChunks(n, [&](size_t b, size_t e) {
        std::vector<float> out((e - b) * 3);
        // RGBA floats in, Lab floats out; α is carried separately.
        cmsDoTransform(mImpl->srgbToLab, rgba + b, out.data(), cmsUInt32Number(e - b));
        for (size_t i = b; i < e; ++i)
            lab[i] = {out[(i - b) * 3], out[(i - b) * 3 + 1], out[(i - b) * 3 + 2], rgba[i].w};
    });
}

void Separator::rgbaToTone(const glm::vec4* rgba, size_t n, ToneValues* tone) const {
    forChunks(n, [&](size_t b, size_t e) {
        // Runs of equal RGBA (neighbouring surface voxels of a flat-coloured part, the common
        // case) go through lcms2 and the table once: the same bits in give the same tone.
        std::vector<glm::vec4> distinct;
        std::vector<uint32_t> of(e - b);
        for (size_t i = b; i < e; ++i) {
            if (i == b || std::memcmp(&rgba[i], &rgba[i - 1], sizeof(glm::vec4)) != 0)
                distinct.push_back(rgba[i]);
            of[i - b] = uint32_t(distinct.size() - 1);
        }
        std::vector<float> out(distinct.size() * 3);
        cmsDoTransform(mImpl->srgbToLab, distinct.data(), out.data(),
                       cmsUInt32Number(distinct.size()));
        std::vector<ToneValues> tones(distinct.size());
        for (size_t k = 0; k < distinct.size(); ++k) {
            const glm::vec4 l{out[k * 3], out[k * 3 + 1], out[k * 3 + 2],
                              std::clamp(distinct[k].w, 0.0f, 1.0f)};
            mImpl->apply(l, tones[k]);
        }
        for (size_t i = b; i < e; ++i)
            tone[i] = tones[of[i - b]];
    });
}

ToneValues Separator::rgbaToTone(const glm::vec4& rgba) const {
    ToneValues t;
    rgbaToTone(&rgba, 1, &t);
    return t;
}

ToneValues Separator::labAlphaToTone(const glm::vec4& labAlpha) const {
    ToneValues t;
    mImpl->apply(labAlpha, t);
    return t;
}

GreyRampNeutrality greyRampNeutrality(
    const Separator& separator,
    const std::function<std::array<double, 3>(const std::array<double, 5>&)>& mediaRelativeLab) {
    GreyRampNeutrality g;
    for (int L = 10; L <= 95; ++L) {
        const ToneValues t = separator.labAlphaToTone(glm::vec4(float(L), 0.0f, 0.0f, 1.0f));
        const std::array<double, 5> tone{t[0], t[1], t[2], t[3], t[4]};
        const std::array<double, 3> lab = mediaRelativeLab(tone);
        g.meanAbsA += std::abs(lab[1]);
        g.meanAbsB += std::abs(lab[2]);
        g.maxAbsA = std::max(g.maxAbsA, std::abs(lab[1]));
        g.maxAbsB = std::max(g.maxAbsB, std::abs(lab[2]));
        g.meanK += tone[3];
        ++g.steps;
    }
    g.meanAbsA /= g.steps;
    g.meanAbsB /= g.steps;
    g.meanK /= g.steps;
    return g;
}

const std::string& Separator::source() const {
    return mImpl->source;
}
const std::string& Separator::description() const {
    return mImpl->description;
}
int Separator::gridSize() const {
    return mImpl->n;
}

} // namespace metamer
