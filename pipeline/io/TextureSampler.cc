// TextureSampler on OpenImageIO 2.4's TextureSystem.
//
// Lookups are bilinear in the full-resolution image (MipModeNoMIP, InterpBilinear, zero
// derivatives): the voxelizer asks for the colour at one surface point, not a filtered
// footprint, so a texel centre returns the texel and a point between texels their bilinear mix.
// Values come back as stored (no colour conversion: sRGB textures stay sRGB 0..1, which is
// what Mesh.h's colour model expects).
//
// Alpha: PNG stores unassociated alpha and OIIO by default premultiplies it on read; the
// system's "unassociatedalpha" attribute keeps RGB as stored, because docs/design.md §"Conventions"
// treats A as translucency, independent of the colour.
//
// Coordinates: OIIO's t runs down from the image's top row; TextureRef::flipV false (OBJ, PLY:
// v = 0 is the bottom row) samples at t = 1 - v, flipV true (glTF: v = 0 is the top) at t = v.
//
// Memory: the tile cache holds at most cacheMegabytes. Untiled files (PNG, JPEG) are cached as
// one tile per image, which is OIIO's default and reads each image once; a texture bigger than
// the cache should be converted to a tiled file (maketx / oiiotool --tile) to be paged.
//
// Threads: sample() may run on many threads at once (the TextureSystem is thread-safe and each
// thread gets its own Perthread record). open() takes a lock, but must not run while another
// thread samples: opening is a set-up step, done for all textures before sampling begins.
#include <metamer/io/TextureSampler.h>

#include <metamer/core/Error.h>

#include <OpenImageIO/texture.h>

#include <deque>
#include <filesystem>
#include <mutex>

namespace metamer {

namespace {
OIIO::TextureOpt::Wrap toOiio(TextureWrap w) {
    switch (w) {
    case TextureWrap::Repeat:
        return OIIO::TextureOpt::WrapPeriodic;
    case TextureWrap::ClampToEdge:
        return OIIO::TextureOpt::WrapClamp;
    case TextureWrap::MirroredRepeat:
        return OIIO::TextureOpt::WrapMirror;
    }
    return OIIO::TextureOpt::WrapPeriodic;
}
} // namespace

struct TextureSampler::Impl {
    struct Entry {
        TextureRef ref;
        OIIO::TextureSystem::TextureHandle* handle = nullptr;
        OIIO::TextureOpt options;
        int channels = 0; ///< channels read: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA
    };
    OIIO::TextureSystem* system = nullptr;
    std::deque<Entry> entries; // a deque: open() must not move entries other threads read
    std::mutex openMutex;
};

TextureSampler::TextureSampler(int cacheMegabytes) : mImpl(std::make_unique<Impl>()) {
    // A private system (shared = false): its settings and cache are ours alone.
    mImpl->system = OIIO::TextureSystem::create(/*shared=*/false);
    mImpl->system->attribute("max_memory_MB", float(std::max(cacheMegabytes, 1)));
    mImpl->system->attribute("unassociatedalpha", 1);
    mImpl->system->attribute("automip", 0);
    mImpl->system->attribute("autotile", 0);
}

TextureSampler::~TextureSampler() {
    if (mImpl && mImpl->system) OIIO::TextureSystem::destroy(mImpl->system);
}

int TextureSampler::open(const TextureRef& texture, const std::string& context) {
    const std::lock_guard<std::mutex> lock(mImpl->openMutex);
    for (size_t i = 0; i < mImpl->entries.size(); ++i) {
        const TextureRef& r = mImpl->entries[i].ref;
        if (r.path == texture.path && r.wrapS == texture.wrapS && r.wrapT == texture.wrapT &&
            r.flipV == texture.flipV)
            return int(i);
    }
    const std::string where = context + ": texture '" + texture.path + "'";
    std::error_code ec;
    if (!std::filesystem::is_regular_file(texture.path, ec))
        throw InputError(where + " does not exist");

    OIIO::TextureSystem* ts = mImpl->system;
    const OIIO::ustring name(texture.path);
    Impl::Entry entry;
    entry.ref = texture;
    entry.handle = ts->get_texture_handle(name);
    int channels = 0;
    if (!entry.handle || !ts->good(entry.handle) ||
        !ts->get_texture_info(entry.handle, nullptr, 0, OIIO::ustring("channels"), OIIO::TypeInt,
                              &channels) ||
        channels < 1) {
        std::string why = ts->geterror();
        if (why.empty()) why = "OpenImageIO cannot read it";
        throw InputError(where + " cannot be read: " + why);
    }
    entry.channels = std::min(channels, 4);
    entry.options.swrap = toOiio(texture.wrapS);
    entry.options.twrap = toOiio(texture.wrapT);
    entry.options.mipmode = OIIO::TextureOpt::MipModeNoMIP;
    entry.options.interpmode = OIIO::TextureOpt::InterpBilinear;
    entry.options.fill = 1.0f;
    mImpl->entries.push_back(entry);
    return int(mImpl->entries.size() - 1);
}

glm::vec4 TextureSampler::sample(int handle, glm::vec2 uv) const {
    const Impl::Entry& e = mImpl->entries[size_t(handle)];
    OIIO::TextureOpt options = e.options; // texture() takes it by non-const reference
    const float s = uv.x;
    const float t = e.ref.flipV ? uv.y : 1.0f - uv.y;
    float texel[4] = {0.0f, 0.0f, 0.0f, 1.0f};
    OIIO::TextureSystem* ts = mImpl->system;
    if (!ts->texture(e.handle, ts->get_perthread_info(), options, s, t, 0.0f, 0.0f, 0.0f, 0.0f,
                     e.channels, texel)) {
        // Opened fine, so only an I/O failure mid-run lands here; the hot path does not throw.
        // Magenta marks it in the print preview, and OIIO keeps the error message.
        return glm::vec4(1.0f, 0.0f, 1.0f, 1.0f);
    }
    switch (e.channels) {
    case 1:
        return glm::vec4(texel[0], texel[0], texel[0], 1.0f);
    case 2:
        return glm::vec4(texel[0], texel[0], texel[0], texel[1]);
    case 3:
        return glm::vec4(texel[0], texel[1], texel[2], 1.0f);
    default:
        return glm::vec4(texel[0], texel[1], texel[2], texel[3]);
    }
}

} // namespace metamer
