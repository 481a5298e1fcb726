// The LUT applier. The DeviceLink's 16-bit nodes are kept as floats; each input is quantised
// to 16 bits as lcms2 does (round half up, clamp), the cell found from i·(n−1)/65535, and the
// 4-D table interpolated like lcms2's Eval4Inputs: tetrahedral in the last three inputs
// (a, b, α) on the two L slices, then linear in L. lcms2 rounds its intermediate results to
// 16 bits; we do not, so the two differ by at most about one 16-bit step.
#include <metamer/color/Separator.h>

#include <metamer/color/Profile.h>
#include <metamer/core/Error.h>

#include <lcms2.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace metamer {

struct Separator::Impl {
    int n = 0;
    std::vector<float> table; // n^4 × 5, 0..1
    size_t stride[4]{};       // in floats
    std::string source, description;
    cmsContext context = nullptr;
    cmsHTRANSFORM srgbToLab = nullptr;

    explicit Impl(const DeviceLink& link) {
        n = link.gridSize;
        table.resize(link.table.size());
        for (size_t i = 0; i < table.size(); ++i) table[i] = float(link.table[i]) / 65535.0f;
        stride[3] = 5;
        for (int d = 2; d >= 0; --d) stride[d] = stride[d + 1] * size_t(n);
        description = link.description;
        context = cmsCreateContext(nullptr, nullptr);
        cmsHPROFILE srgb = cmsCreate_sRGBProfileTHR(context);
        cmsHPROFILE lab = cmsCreateLab4ProfileTHR(context, nullptr);
        // NOCACHE: the transform is shared by threads.
        srgbToLab = cmsCreateTransformTHR(context, srgb, TYPE_RGBA_FLT, lab, TYPE_Lab_FLT,
                                          INTENT_RELATIVE_COLORIMETRIC,
                                          cmsFLAGS_NOCACHE);
        cmsCloseProfile(srgb);
        cmsCloseProfile(lab);
        if (!srgbToLab) throw Error("separate: lcms2 cannot build the sRGB → Lab transform");
    }
    ~Impl() {
        if (srgbToLab) cmsDeleteTransform(srgbToLab);
        if (context) cmsDeleteContext(context);
    }

    /// 16-bit quantisation of an encoded input, then its cell and fraction.
    void locate(float v, int& cell, float& frac, bool& top) const {
        const double q = std::clamp(std::floor(double(v) * 65535.0 + 0.5), 0.0, 65535.0);
        const double t = q * double(n - 1) / 65535.0;
        cell = std::min(int(t), n - 1);
        frac = float(t - cell);
        top = q >= 65535.0; // lcms does not step past the last node
    }

    void apply(const glm::vec4& labAlpha, ToneValues& out) const {
        const float enc[4] = {labAlpha.x / 100.0f, (labAlpha.y + 128.0f) / 255.0f,
                              (labAlpha.z + 128.0f) / 255.0f, labAlpha.w};
        int c[4];
        float f[4];
        bool top[4];
        for (int d = 0; d < 4; ++d) locate(enc[d], c[d], f[d], top[d]);
        const size_t X0 = size_t(c[1]) * stride[1], X1 = X0 + (top[1] ? 0 : stride[1]);
        const size_t Y0 = size_t(c[2]) * stride[2], Y1 = Y0 + (top[2] ? 0 : stride[2]);
        const size_t Z0 = size_t(c[3]) * stride[3], Z1 = Z0 + (top[3] ? 0 : stride[3]);
        const float rx = f[1], ry = f[2], rz = f[3];
        // The tetrahedron of (rx, ry, rz): the path of corners from (0,0,0) to (1,1,1).
        size_t p1, p2;
        float w1, w2, w3;
        if (rx >= ry && ry >= rz) p1 = X1 + Y0 + Z0, p2 = X1 + Y1 + Z0, w1 = rx, w2 = ry, w3 = rz;
        else if (rx >= rz && rz >= ry) p1 = X1 + Y0 + Z0, p2 = X1 + Y0 + Z1, w1 = rx, w2 = rz, w3 = ry;
        else if (rz >= rx && rx >= ry) p1 = X0 + Y0 + Z1, p2 = X1 + Y0 + Z1, w1 = rz, w2 = rx, w3 = ry;
        else if (ry >= rx && rx >= rz) p1 = X0 + Y1 + Z0, p2 = X1 + Y1 + Z0, w1 = ry, w2 = rx, w3 = rz;
        else if (ry >= rz && rz >= rx) p1 = X0 + Y1 + Z0, p2 = X0 + Y1 + Z1, w1 = ry, w2 = rz, w3 = rx;
        else p1 = X0 + Y0 + Z1, p2 = X0 + Y1 + Z1, w1 = rz, w2 = ry, w3 = rx;
        const size_t p0 = X0 + Y0 + Z0, p3 = X1 + Y1 + Z1;
        const size_t K0 = size_t(c[0]) * stride[0], K1 = K0 + (top[0] ? 0 : stride[0]);
        const float* a = table.data() + K0;
        const float* b = table.data() + K1;
        const float rk = f[0];
        for (size_t o = 0; o < 5; ++o) {
            const float va = a[p0 + o] + w1 * (a[p1 + o] - a[p0 + o]) +
                             w2 * (a[p2 + o] - a[p1 + o]) + w3 * (a[p3 + o] - a[p2 + o]);
            const float vb = b[p0 + o] + w1 * (b[p1 + o] - b[p0 + o]) +
                             w2 * (b[p2 + o] - b[p1 + o]) + w3 * (b[p3 + o] - b[p2 + o]);
            out[o] = std::clamp(va + rk * (vb - va), 0.0f, 1.0f);
        }
    }
};

namespace {

constexpr size_t kChunk = 4096;

template <typename F>
void forChunks(size_t n, F&& f) {
    if (n <= kChunk) {
        f(size_t(0), n);
        return;
    }
    tbb::parallel_for(size_t(0), (n + kChunk - 1) / kChunk, [&](size_t c) {
        f(c * kChunk, std::min(n, (c + 1) * kChunk));
    });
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
        for (size_t i = b; i < e; ++i) mImpl->apply(labAlpha[i], tone[i]);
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
        std::vector<glm::vec4> lab(e - b);
        std::vector<float> out((e - b) * 3);
        cmsDoTransform(mImpl->srgbToLab, rgba + b, out.data(), cmsUInt32Number(e - b));
        for (size_t i = b; i < e; ++i) {
            const glm::vec4 l{out[(i - b) * 3], out[(i - b) * 3 + 1], out[(i - b) * 3 + 2],
                              std::clamp(rgba[i].w, 0.0f, 1.0f)};
            mImpl->apply(l, tone[i]);
        }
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

const std::string& Separator::source() const { return mImpl->source; }
const std::string& Separator::description() const { return mImpl->description; }
int Separator::gridSize() const { return mImpl->n; }

} // namespace metamer
