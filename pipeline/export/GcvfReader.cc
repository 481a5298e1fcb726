// Reading a GrabCAD Voxel Print job back into material indices: the manifest (or
// ConfigFile.xml) for the geometry and the colour table, then one layer PNG at a time, from the
// zip through libzip (checked against its CRC) or from the folder, decoded from memory by OIIO.
#include <metamer/core/Error.h>
#include <metamer/export/GcvfReader.h>
#include <metamer/export/GcvfWriter.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <zip.h>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <unordered_map>
#include <vector>

namespace metamer {

namespace fs = std::filesystem;

namespace {

constexpr double kMmPerInch = 25.4;

std::string rgbaText(const std::array<uint8_t, 4>& c) {
    return "(" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) +
           ", " + std::to_string(c[3]) + ")";
}

uint32_t pack(const uint8_t* p) {
    return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

/// The text between the first <tag> and its </tag> at or after `from` (false if there is none);
/// `end` gets the position after </tag>.
bool xmlField(const std::string& xml, const std::string& tag, std::string& value, size_t from = 0,
              size_t* end = nullptr) {
    const std::string open = "<" + tag + ">", close = "</" + tag + ">";
    const size_t a = xml.find(open, from);
    if (a == std::string::npos) return false;
    const size_t b = xml.find(close, a + open.size());
    if (b == std::string::npos) return false;
    value = xml.substr(a + open.size(), b - a - open.size());
    if (end) *end = b + close.size();
    return true;
}

/// ConfigFile.xml's names are XML-escaped (GcvfWriter's xmlEscape); undo the five entities.
std::string xmlUnescape(const std::string& s) {
    static const std::pair<const char*, char> kEntities[] = {
        {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
    std::string out;
    for (size_t i = 0; i < s.size();) {
        bool done = false;
        if (s[i] == '&')
            for (const auto& [entity, c] : kEntities) {
                const size_t n = std::char_traits<char>::length(entity);
                if (s.compare(i, n, entity) == 0) {
                    out += c;
                    i += n;
                    done = true;
                    break;
                }
            }
        if (!done) out += s[i++];
    }
    return out;
}

} // namespace

bool isGcvfJobPath(const std::string& path) {
    if (path.size() >= 5 && path.compare(path.size() - 5, 5, ".gcvf") == 0) return true;
    std::error_code ec;
    return fs::is_directory(path, ec) && fs::is_regular_file(fs::path(path) / "ConfigFile.xml", ec);
}

struct GcvfReader::Impl {
    std::string path;
    zip_t* zip = nullptr;
    mutable std::mutex zipMutex; // libzip's archive handle is not thread-safe
    MaterialVolumeInfo info;
    int32_t layers = 0;
    std::string prefix = "slice_";
    std::array<uint8_t, 4> background{0, 0, 0, 0};
    std::unordered_map<uint32_t, uint8_t> indexOf; // packed RGBA → material index (0: empty)

    ~Impl() {
        if (zip) zip_discard(zip); // opened read-only
    }

    [[noreturn]] void fail(const std::string& what) const { throw InputError(path + ": " + what); }

    bool has(const std::string& name) const {
        if (!zip) return fs::is_regular_file(fs::path(path) / name);
        std::lock_guard<std::mutex> lock(zipMutex);
        return zip_name_locate(zip, name.c_str(), 0) >= 0;
    }

    std::string read(const std::string& name) const {
        if (!zip) {
            std::ifstream in(fs::path(path) / name, std::ios::binary);
            if (!in) fail(name + " is missing");
            std::ostringstream ss;
            ss << in.rdbuf();
            if (!in) fail("cannot read " + name);
            return ss.str();
        }
        std::lock_guard<std::mutex> lock(zipMutex);
        const zip_int64_t index = zip_name_locate(zip, name.c_str(), 0);
        if (index < 0) fail(name + " is missing (a truncated or partial job?)");
        zip_stat_t st;
        zip_file_t* f = nullptr;
        if (zip_stat_index(zip, zip_uint64_t(index), 0, &st) != 0 ||
            !(f = zip_fopen_index(zip, zip_uint64_t(index), 0)))
            fail("cannot read " + name + ": " + zip_strerror(zip));
        std::string bytes(size_t(st.size), '\0');
        const zip_int64_t got = zip_fread(f, bytes.data(), st.size);
        // libzip checks the entry's CRC when a read reaches its end.
        char extra;
        const zip_int64_t after = got == zip_int64_t(st.size) ? zip_fread(f, &extra, 1) : -1;
        zip_fclose(f);
        if (got != zip_int64_t(st.size) || after != 0)
            fail(name + " is damaged (its bytes do not match its CRC; a truncated or corrupted "
                        "job?)");
        return bytes;
    }

    void fromManifest(const nlohmann::json& m) {
        if (!m.is_object() || m.value("format", "") != "metamer grabcad voxel print")
            fail("manifest.json is not a metamer GrabCAD job manifest");
        try {
            const auto& size = m.at("size");
            info.dims = {size.at(0).get<int32_t>(), size.at(1).get<int32_t>(),
                         m.at("model_slices").get<int32_t>()};
            layers = m.at("slice_count").get<int32_t>();
            const auto& dpi = m.at("dpi");
            info.voxelSize = {kMmPerInch / dpi.at(0).get<double>(),
                              kMmPerInch / dpi.at(1).get<double>(),
                              m.at("layer_thickness_nm").get<double>() / 1e6};
            const auto& o = m.at("origin_mm");
            info.originMm = {o.at(0).get<double>(), o.at(1).get<double>(), o.at(2).get<double>()};
            const auto& bg = m.at("background_rgba");
            for (size_t k = 0; k < 4; ++k)
                background[k] = uint8_t(bg.at(k).get<int>());
            nlohmann::json table = nlohmann::json::array();
            for (const auto& e : m.at("materials"))
                table.push_back(
                    {{"index", e.at("index")}, {"name", e.at("name")}, {"rgba", e.at("rgba")}});
            info.materials = materialsFromJson(table, path + ": manifest.json");
            if (m.contains("input") && m["input"].contains("metadata") &&
                m["input"]["metadata"].is_object())
                info.metadata = m["input"]["metadata"];
        } catch (const nlohmann::json::exception& e) {
            fail("manifest.json lacks a field of a job or has one of the wrong type (" +
                 std::string(e.what()) + ")");
        }
    }

    void fromConfig(const std::string& xml) {
        auto number = [&](const std::string& tag) {
            std::string v;
            if (!xmlField(xml, tag, v)) fail("ConfigFile.xml has no <" + tag + ">");
            try {
                return std::stoll(v);
            } catch (const std::exception&) {
                fail("ConfigFile.xml: <" + tag + "> is not a number: " + v);
            }
        };
        auto rgba = [&](const std::string& text, const std::string& what) {
            std::istringstream ss(text);
            std::array<uint8_t, 4> c{};
            for (size_t k = 0; k < 4; ++k) {
                int v = -1;
                if (!(ss >> v) || v < 0 || v > 255)
                    fail("ConfigFile.xml: " + what + " is not 4 integers 0..255: " + text);
                c[k] = uint8_t(v);
            }
            return c;
        };
        const long long dpiX = number("XDpi"), dpiY = number("YDpi");
        const long long nm = number("SliceThicknessNanoMeter");
        if (dpiX < 1 || dpiY < 1 || nm < 1) fail("ConfigFile.xml gives a dpi or thickness <= 0");
        info.voxelSize = {kMmPerInch / double(dpiX), kMmPerInch / double(dpiY), double(nm) / 1e6};
        info.dims = {int32_t(number("SliceWidth")), int32_t(number("SliceHeight")),
                     int32_t(number("NumberOfSlices"))};
        layers = info.dims.z;
        std::string value;
        if (xmlField(xml, "ImageFilePrefix", value)) prefix = value;
        if (xmlField(xml, "BackGroundMaterialRGBA", value))
            background = rgba(value, "BackGroundMaterialRGBA");
        size_t at = 0, end = 0;
        std::string block;
        while (xmlField(xml, "Material", block, at, &end)) {
            MaterialInfo m;
            std::string name, colour;
            if (!xmlField(block, "Name", name) || !xmlField(block, "RGBA", colour))
                fail("ConfigFile.xml: a <Material> without <Name> or <RGBA>");
            m.name = xmlUnescape(name);
            m.rgba = rgba(colour, "the RGBA of " + m.name);
            info.materials.push_back(m);
            at = end;
        }
    }
};

GcvfReader::GcvfReader(const std::string& path) : mImpl(std::make_unique<Impl>()) {
    Impl& s = *mImpl;
    s.path = path;
    if (fs::is_regular_file(path)) {
        int error = 0;
        s.zip = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &error);
        if (!s.zip) {
            zip_error_t e;
            zip_error_init_with_code(&e, error);
            const std::string msg = zip_error_strerror(&e);
            zip_error_fini(&e);
            s.fail("not a readable .gcvf job (" + msg + "); a truncated or partial file?");
        }
    } else if (!fs::is_directory(path)) {
        s.fail("no such file or folder");
    }
    if (s.has("manifest.json")) {
        try {
            s.fromManifest(nlohmann::json::parse(s.read("manifest.json")));
        } catch (const nlohmann::json::parse_error& e) {
            s.fail("manifest.json is not valid JSON (" + std::string(e.what()) + ")");
        }
    } else if (s.has("ConfigFile.xml")) {
        s.fromConfig(s.read("ConfigFile.xml"));
    } else {
        s.fail("not a GrabCAD Voxel Print job (no ConfigFile.xml or manifest.json)");
    }
    if (s.info.dims.x < 1 || s.info.dims.y < 1 || s.info.dims.z < 1 || s.layers < s.info.dims.z)
        s.fail("the job's size is impossible (" + std::to_string(s.info.dims.x) + " x " +
               std::to_string(s.info.dims.y) + ", " + std::to_string(s.info.dims.z) + " layers)");
    if (s.info.materials.empty() || s.info.materials.size() > 255)
        s.fail("the job lists " + std::to_string(s.info.materials.size()) +
               " materials; a job has 1 to 255");
    s.indexOf[pack(s.background.data())] = 0;
    for (size_t i = 0; i < s.info.materials.size(); ++i) {
        const MaterialInfo& m = s.info.materials[i];
        if (!s.indexOf.emplace(pack(m.rgba.data()), uint8_t(i + 1)).second)
            s.fail("material " + m.name + " has the RGBA " + rgbaText(m.rgba) +
                   " of the background or of another material");
    }
}

GcvfReader::~GcvfReader() = default;

const MaterialVolumeInfo& GcvfReader::info() const {
    return mImpl->info;
}
int32_t GcvfReader::layerCount() const {
    return mImpl->layers;
}
const std::array<uint8_t, 4>& GcvfReader::background() const {
    return mImpl->background;
}

void GcvfReader::readLayer(int32_t z, uint8_t* out) const {
    const Impl& s = *mImpl;
    if (z < 0 || z >= s.info.dims.z)
        throw Error(s.path + ": layer " + std::to_string(z) + " is outside 0.." +
                    std::to_string(s.info.dims.z - 1));
    const std::string name = s.prefix + std::to_string(z) + ".png";
    if (!s.has(name)) s.fail("layer " + name + " is missing (a truncated or partial job?)");
    const std::string bytes = s.read(name);
    const int W = s.info.dims.x, H = s.info.dims.y;
    OIIO::Filesystem::IOMemReader memory(bytes.data(), bytes.size());
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    void* proxy = &memory;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    auto in = OIIO::ImageInput::create("png");
    OIIO::ImageSpec spec;
    if (!in || !in->open(name, spec, config))
        s.fail("layer " + name + " is not a readable PNG (" +
               (in ? in->geterror() : OIIO::geterror()) + ")");
    if (spec.width != W || spec.height != H || spec.nchannels != 4 ||
        spec.format != OIIO::TypeDesc::UINT8) {
        in->close();
        s.fail("layer " + name + " is " + std::to_string(spec.width) + " x " +
               std::to_string(spec.height) + " pixels with " + std::to_string(spec.nchannels) +
               " channels of " + spec.format.c_str() + "; the job's layers are " +
               std::to_string(W) + " x " + std::to_string(H) + " 8-bit RGBA");
    }
    std::vector<uint8_t> rgba(size_t(W) * size_t(H) * 4);
    const bool ok = in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, rgba.data());
    const std::string error = ok ? std::string() : in->geterror();
    in->close();
    if (!ok) s.fail("layer " + name + " cannot be decoded (" + error + ")");
    for (int r = 0; r < H; ++r) {
        const uint8_t* row = rgba.data() + size_t(r) * size_t(W) * 4;
        uint8_t* dst = out + size_t(H - 1 - r) * size_t(W); // row 0 is the maximum y
        uint32_t lastKey = pack(row);
        uint8_t lastIndex = 0;
        bool known = false;
        for (int c = 0; c < W; ++c) {
            const uint32_t key = pack(row + 4 * size_t(c));
            if (!known || key != lastKey) {
                const auto it = s.indexOf.find(key);
                if (it == s.indexOf.end()) {
                    const uint8_t* p = row + 4 * size_t(c);
                    s.fail("layer " + name + ", pixel (" + std::to_string(c) + ", " +
                           std::to_string(r) + "): colour " + rgbaText({p[0], p[1], p[2], p[3]}) +
                           " is neither the background nor a material of the job");
                }
                lastKey = key;
                lastIndex = it->second;
                known = true;
            }
            dst[c] = lastIndex;
        }
    }
}

} // namespace metamer
