// The DeviceLink as an ICC v2 profile written and read with lcms2 (docs/design.md
// §"The DeviceLink"): lut16Type (input curves: identity for L, a, b and the α curve that places the
// α nodes; one 16-bit CLUT with the same grid size for all inputs; identity output curves), so
// ArgyllCMS 2.3, which refuses v4, reads it too. The printer model rides along in a private tag of
// ICC dataType (ASCII JSON); unknown tags are ignored by other CMMs.
#include <metamer/color/Profile.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>

#include <lcms2.h>
#include <lcms2_plugin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>

namespace metamer {

namespace {

constexpr cmsTagSignature kModelTag = cmsTagSignature(0x6D746D46); // 'mtmF'
constexpr uint32_t kDataType = 0x64617461;                         // 'data'

struct Context {
    std::string message;
    cmsContext ctx = nullptr;
    Context() {
        ctx = cmsCreateContext(nullptr, this);
        cmsSetLogErrorHandlerTHR(ctx, [](cmsContext c, cmsUInt32Number, const char* text) {
            auto* self = static_cast<Context*>(cmsGetContextUserData(c));
            if (self && self->message.empty() && text) self->message = text;
        });
    }
    ~Context() { cmsDeleteContext(ctx); }
};

struct ProfileCloser {
    void operator()(void* h) const {
        if (h) cmsCloseProfile(h);
    }
};
using ProfileHandle = std::unique_ptr<void, ProfileCloser>;

void putBigEndian32(std::vector<uint8_t>& out, uint32_t v) {
    for (int s = 24; s >= 0; s -= 8)
        out.push_back(uint8_t(v >> s));
}

nlohmann::json optionsJson(const ProfileOptions& o) {
    return {{"grid_size", o.gridSize},
            {"black_generation", o.blackGeneration},
            {"gamma_samples", o.gammaSamples},
            {"yule_nielsen", o.yuleNielsen}};
}

struct SamplerCargo {
    const DeviceLink* link;
};

int sampleTable(const cmsUInt16Number in[], cmsUInt16Number out[], void* cargo) {
    const DeviceLink& link = *static_cast<SamplerCargo*>(cargo)->link;
    const int n = link.gridSize;
    size_t node = 0;
    for (int d = 0; d < 4; ++d) {
        const size_t i = size_t(std::lround(double(in[d]) * (n - 1) / 65535.0));
        node = node * size_t(n) + i;
    }
    for (size_t c = 0; c < 5; ++c)
        out[c] = link.table[node * 5 + c];
    return 1;
}

/// Copies the CLUT's 16-bit nodes when the rest of the pipeline is identity curves (the
/// links we write): exact, so reading a written link gives back the table written.
/// Evaluating the pipeline at the nodes instead goes through lut16's tabulated identity
/// curves, whose interpolation can move a node input by a 16-bit step and so blend in a
/// little of the neighbouring nodes.
bool copyClut(const cmsPipeline* pipeline, DeviceLink& link) {
    const _cmsStageCLutData* clut = nullptr;
    std::vector<uint16_t> alphaCurve;
    for (cmsStage* s = cmsPipelineGetPtrToFirstStage(pipeline); s; s = cmsStageNext(s)) {
        if (cmsStageType(s) == cmsSigCurveSetElemType) {
            const auto* curves = static_cast<const _cmsStageToneCurvesData*>(cmsStageData(s));
            for (cmsUInt32Number i = 0; i < curves->nCurves; ++i) {
                const cmsToneCurve* curve = curves->TheCurves[i];
                if (cmsIsToneCurveLinear(curve)) continue;
                // The α input curve of our links (issue 21): kept as its table, so the CLUT
                // is still copied exactly and the Separator applies the curve as lcms2 does.
                const bool alphaInput = !clut && curves->nCurves == 4 && i == 3;
                const cmsUInt32Number entries = cmsGetToneCurveEstimatedTableEntries(curve);
                const cmsUInt16Number* table = cmsGetToneCurveEstimatedTable(curve);
                if (!alphaInput || entries != cmsUInt32Number(kAlphaCurveEntries) || !table)
                    return false;
                alphaCurve.assign(table, table + entries);
            }
        } else if (cmsStageType(s) == cmsSigCLutElemType && !clut) {
            clut = static_cast<const _cmsStageCLutData*>(cmsStageData(s));
            if (clut->HasFloatValues) return false;
        } else {
            return false;
        }
    }
    const size_t count = size_t(link.gridSize) * link.gridSize * link.gridSize * link.gridSize * 5;
    if (!clut || clut->nEntries != count) return false;
    link.table.assign(clut->Tab.T, clut->Tab.T + count);
    link.alphaCurve = std::move(alphaCurve);
    return true;
}

/// Samples any 4 → 5 pipeline at the grid nodes.
void sampleNodes(const cmsPipeline* pipeline, DeviceLink& link) {
    const int n = link.gridSize;
    link.table.resize(size_t(n) * n * n * n * 5);
    cmsUInt16Number in[4], out[5];
    size_t node = 0;
    for (int i0 = 0; i0 < n; ++i0)
        for (int i1 = 0; i1 < n; ++i1)
            for (int i2 = 0; i2 < n; ++i2)
                for (int i3 = 0; i3 < n; ++i3, ++node) {
                    const int idx[4] = {i0, i1, i2, i3};
                    for (int d = 0; d < 4; ++d)
                        in[d] = cmsUInt16Number(std::lround(idx[d] * 65535.0 / (n - 1)));
                    cmsPipelineEval16(in, out, pipeline);
                    std::memcpy(&link.table[node * 5], out, sizeof(out));
                }
}

} // namespace

bool hasPrinterModel(const DeviceLink& link) {
    return !link.printer.levels(0).empty();
}

std::vector<double> topStepAlphaNodes(int n) {
    std::vector<double> nodes;
    if (n <= 2) {
        for (int i = 0; i < n; ++i)
            nodes.push_back(n > 1 ? double(i) / (n - 1) : 0.0);
        return nodes;
    }
    for (int i = 0; i <= n - 2; ++i) {
        const double u = 1.0 - double(i) / (n - 2);
        nodes.push_back(double(std::lround(254.0 * (1.0 - u * u))) / 255.0);
    }
    nodes.push_back(1.0);
    return nodes;
}

std::vector<uint16_t> alphaCurveFor(const std::vector<double>& nodes) {
    const size_t n = nodes.size();
    if (n < 2 || nodes.front() != 0.0 || nodes.back() != 1.0)
        throw Error("alpha curve: the nodes must run from 0 to 1");
    std::vector<uint16_t> curve(kAlphaCurveEntries);
    size_t i = 0;
    for (int j = 0; j < kAlphaCurveEntries; ++j) {
        const double alpha = double(j) / (kAlphaCurveEntries - 1);
        while (i + 2 < n && nodes[i + 1] <= alpha)
            ++i;
        const double span = nodes[i + 1] - nodes[i];
        if (!(span > 0.0)) throw Error("alpha curve: the nodes must increase");
        const double x = double(i) + std::clamp((alpha - nodes[i]) / span, 0.0, 1.0);
        curve[size_t(j)] = uint16_t(std::lround(x * 65535.0 / double(n - 1)));
    }
    return curve;
}

std::vector<double> alphaNodes(const DeviceLink& link) {
    const int n = link.gridSize;
    std::vector<double> nodes;
    for (int i = 0; i < n; ++i) {
        if (link.alphaCurve.empty() || n < 2) {
            nodes.push_back(n > 1 ? double(i) / (n - 1) : 0.0);
            continue;
        }
        // Where the curve reaches node i: an entry that holds it exactly (the curves we
        // write), else linear between the entries around it.
        const std::vector<uint16_t>& c = link.alphaCurve;
        const double position = double(i) * 65535.0 / double(n - 1);
        const double last = double(c.size() - 1);
        const auto exact = std::find(c.begin(), c.end(), uint16_t(std::lround(position)));
        double alpha = c.back() < position ? 1.0 : 0.0;
        if (exact != c.end())
            alpha = double(exact - c.begin()) / last;
        else
            for (size_t j = 0; j + 1 < c.size(); ++j)
                if (c[j] <= position && c[j + 1] > position) {
                    alpha = (double(j) + (position - c[j]) / double(c[j + 1] - c[j])) / last;
                    break;
                }
        nodes.push_back(alpha);
    }
    return nodes;
}

std::vector<uint8_t> deviceLinkBytes(const DeviceLink& link) {
    Context c;
    ProfileHandle h(cmsCreateProfilePlaceholder(c.ctx));
    if (!h) throw Error("write profile: lcms2 cannot create a profile");
    cmsSetProfileVersion(h.get(), 2.4);
    cmsSetDeviceClass(h.get(), cmsSigLinkClass);
    cmsSetColorSpace(h.get(), cmsSig4colorData);
    cmsSetPCS(h.get(), cmsSig5colorData); // for links the PCS field is the output space
    cmsSetHeaderRenderingIntent(h.get(), INTENT_PERCEPTUAL);

    const int n = link.gridSize;
    cmsUInt32Number grid[4] = {cmsUInt32Number(n), cmsUInt32Number(n), cmsUInt32Number(n),
                               cmsUInt32Number(n)};
    cmsPipeline* pipeline = cmsPipelineAlloc(c.ctx, 4, 5);
    cmsStage* clut = cmsStageAllocCLut16bitGranular(c.ctx, grid, 4, 5, nullptr);
    SamplerCargo cargo{&link};
    if (!pipeline || !clut || !cmsStageSampleCLut16bit(clut, sampleTable, &cargo, 0))
        throw Error("write profile: lcms2 cannot build the lookup table " + c.message);
    if (link.alphaCurve.empty()) {
        cmsPipelineInsertStage(pipeline, cmsAT_BEGIN, cmsStageAllocToneCurves(c.ctx, 4, nullptr));
    } else {
        // lut16 holds one table length for all inputs: L, a, b get identity tables of the α
        // curve's length (entries j · 257, which lcms2 interpolates back to the input exactly).
        if (link.alphaCurve.size() != size_t(kAlphaCurveEntries))
            throw Error("write profile: the alpha curve needs " +
                        std::to_string(kAlphaCurveEntries) + " entries");
        std::vector<uint16_t> identity(static_cast<size_t>(kAlphaCurveEntries));
        for (size_t j = 0; j < identity.size(); ++j)
            identity[j] = uint16_t(std::lround(double(j) * 65535.0 / double(identity.size() - 1)));
        cmsToneCurve* curves[4] = {};
        for (int d = 0; d < 4; ++d)
            curves[d] =
                cmsBuildTabulatedToneCurve16(c.ctx, cmsUInt32Number(kAlphaCurveEntries),
                                             d == 3 ? link.alphaCurve.data() : identity.data());
        cmsStage* stage = curves[0] && curves[1] && curves[2] && curves[3]
                              ? cmsStageAllocToneCurves(c.ctx, 4, curves)
                              : nullptr;
        for (cmsToneCurve* curve : curves)
            if (curve) cmsFreeToneCurve(curve);
        if (!stage) throw Error("write profile: lcms2 cannot build the input curves " + c.message);
        cmsPipelineInsertStage(pipeline, cmsAT_BEGIN, stage);
    }
    cmsPipelineInsertStage(pipeline, cmsAT_END, clut);
    cmsPipelineInsertStage(pipeline, cmsAT_END, cmsStageAllocToneCurves(c.ctx, 5, nullptr));
    const bool ok = cmsWriteTag(h.get(), cmsSigAToB0Tag, pipeline);
    cmsPipelineFree(pipeline);
    if (!ok) throw Error("write profile: lcms2 cannot store the lookup table " + c.message);

    auto text = [&](cmsTagSignature sig, const std::string& value) {
        cmsMLU* mlu = cmsMLUalloc(c.ctx, 1);
        cmsMLUsetASCII(mlu, "en", "US", value.c_str());
        cmsWriteTag(h.get(), sig, mlu);
        cmsMLUfree(mlu);
    };
    text(cmsSigProfileDescriptionTag,
         link.description.empty() ? "Metamer Lab+alpha -> CMYK+gamma" : link.description);
    text(cmsSigCopyrightTag, "No copyright, use freely");

    if (hasPrinterModel(link)) {
        nlohmann::json payload = {{"format", "metamer-printer-model"},
                                  {"version", 1},
                                  {"options", optionsJson(link.options)},
                                  {"model", link.printer.toJson()}};
        const std::string json = payload.dump();
        std::vector<uint8_t> tag;
        putBigEndian32(tag, kDataType);
        putBigEndian32(tag, 0); // reserved
        putBigEndian32(tag, 0); // dataType flag: ASCII
        tag.insert(tag.end(), json.begin(), json.end());
        tag.push_back(0);
        if (!cmsWriteRawTag(h.get(), kModelTag, tag.data(), cmsUInt32Number(tag.size())))
            throw Error("write profile: lcms2 cannot store the printer model " + c.message);
    }

    cmsUInt32Number bytes = 0;
    if (!cmsSaveProfileToMem(h.get(), nullptr, &bytes))
        throw Error("write profile: lcms2 cannot serialise the profile " + c.message);
    std::vector<uint8_t> out(bytes);
    if (!cmsSaveProfileToMem(h.get(), out.data(), &bytes))
        throw Error("write profile: lcms2 cannot serialise the profile " + c.message);
    // A fixed creation date (header bytes 24..35) so that equal inputs give equal bytes.
    const uint16_t date[6] = {2018, 8, 1, 0, 0, 0};
    for (int i = 0; i < 6; ++i) {
        out[size_t(24 + 2 * i)] = uint8_t(date[i] >> 8);
        out[size_t(25 + 2 * i)] = uint8_t(date[i] & 0xff);
    }
    return out;
}

void writeDeviceLink(const std::string& path, const DeviceLink& link) {
    const std::vector<uint8_t> bytes = deviceLinkBytes(link);
    writeFileAtomically(path,
                        std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                        "write profile: " + path);
}

DeviceLink readDeviceLink(const std::vector<uint8_t>& bytes, const std::string& name) {
    Context c;
    ProfileHandle h(cmsOpenProfileFromMemTHR(c.ctx, bytes.data(), cmsUInt32Number(bytes.size())));
    if (!h)
        throw InputError("read profile: " + name + ": not an ICC profile" +
                         (c.message.empty() ? "" : " (" + c.message + ")"));
    if (cmsGetDeviceClass(h.get()) != cmsSigLinkClass ||
        cmsGetColorSpace(h.get()) != cmsSig4colorData || cmsGetPCS(h.get()) != cmsSig5colorData)
        throw InputError("read profile: " + name +
                         ": not a 4 → 5 channel DeviceLink (Lab+α → CMYK+γ)");
    const auto* pipeline = static_cast<const cmsPipeline*>(cmsReadTag(h.get(), cmsSigAToB0Tag));
    if (!pipeline || cmsPipelineInputChannels(pipeline) != 4 ||
        cmsPipelineOutputChannels(pipeline) != 5)
        throw InputError("read profile: " + name + ": no 4 → 5 channel A2B0 lookup table");
    int n = 0;
    for (cmsStage* s = cmsPipelineGetPtrToFirstStage(pipeline); s; s = cmsStageNext(s)) {
        if (cmsStageType(s) != cmsSigCLutElemType) continue;
        const auto* data = static_cast<const _cmsStageCLutData*>(cmsStageData(s));
        n = int(data->Params->nSamples[0]);
        for (int d = 1; d < 4; ++d)
            if (int(data->Params->nSamples[d]) != n)
                throw InputError("read profile: " + name + ": the grid differs between inputs");
    }
    if (n < 2) throw InputError("read profile: " + name + ": the lookup table has no grid");

    DeviceLink link;
    link.gridSize = n;
    if (!copyClut(pipeline, link)) sampleNodes(pipeline, link);
    char description[256] = {0};
    cmsGetProfileInfoASCII(h.get(), cmsInfoDescription, "en", "US", description,
                           sizeof(description));
    link.description = description;

    const cmsUInt32Number size = cmsReadRawTag(h.get(), kModelTag, nullptr, 0);
    if (size > 12) {
        std::vector<uint8_t> raw(size);
        cmsReadRawTag(h.get(), kModelTag, raw.data(), size);
        std::string json(raw.begin() + 12, raw.end());
        while (!json.empty() && json.back() == '\0')
            json.pop_back();
        try {
            const auto j = nlohmann::json::parse(json);
            if (j.at("format") != "metamer-printer-model") throw InputError("unknown model format");
            link.printer = PrinterModel::fromJson(j.at("model"));
            const auto& o = j.at("options");
            link.options.gridSize = o.at("grid_size").get<int>();
            link.options.blackGeneration = o.at("black_generation").get<double>();
            link.options.gammaSamples = o.at("gamma_samples").get<int>();
            link.options.yuleNielsen = o.at("yule_nielsen").get<double>();
        } catch (const nlohmann::json::exception& e) {
            throw InputError("read profile: " + name + ": broken printer model tag (" + e.what() +
                             ")");
        } catch (const InputError& e) {
            throw InputError("read profile: " + name + ": " + e.what());
        }
    }
    return link;
}

DeviceLink readDeviceLink(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    if (!file) throw InputError("read profile: " + path + ": cannot open the file");
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(file)),
                                     std::istreambuf_iterator<char>());
    return readDeviceLink(bytes, path);
}

} // namespace metamer
