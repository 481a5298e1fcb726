/// @file Separator.h
/// @brief Applying a colour-and-translucency DeviceLink: sRGB+α or CIELAB+α → CMYKγ.
///
/// The table is interpolated as lcms2 does for a 16-bit 4-input CLUT (inputs quantised to
/// 16 bits; linear in L, tetrahedral in a, b, α), so results equal lcms2's cmsDoTransform and
/// ArgyllCMS's xicclu within 16-bit quantisation. sRGB is converted to CIELAB D50 by lcms2
/// (relative colorimetric). All methods are const, thread-safe and deterministic; the array
/// calls split large inputs over threads.
#pragma once

#include <glm/vec4.hpp>

#include <array>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace metamer {

struct DeviceLink;

/// C, M, Y, K, γ, 0..1.
using ToneValues = std::array<float, 5>;

class Separator {
public:
    /// Loads a DeviceLink; an empty path selects the default profile shipped with Metamer.
    /// InputError naming the file if it is not a Lab+α → CMYK+γ link.
    explicit Separator(const std::string& profilePath);
    explicit Separator(const DeviceLink& link);
    ~Separator();
    Separator(Separator&&) noexcept;
    Separator& operator=(Separator&&) noexcept;

    /// rgba: sRGB 0..1 (not premultiplied) and relative α 0..1 (1 = most opaque).
    void rgbaToTone(const glm::vec4* rgba, size_t n, ToneValues* tone) const;
    /// labAlpha: CIELAB D50 (L 0..100, a, b −128..127) and relative α 0..1.
    void labAlphaToTone(const glm::vec4* labAlpha, size_t n, ToneValues* tone) const;
    /// CIELAB D50 of sRGB colours (lcms2), L a b in x y z.
    void rgbToLab(const glm::vec4* rgba, size_t n, glm::vec4* lab) const;

    ToneValues rgbaToTone(const glm::vec4& rgba) const;
    ToneValues labAlphaToTone(const glm::vec4& labAlpha) const;

    /// The file name (or "default") and the profile's description.
    const std::string& source() const;
    const std::string& description() const;
    int gridSize() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// How neutral a table's opaque greys print (issue 21's black generation): the ramp L* 10, 11,
/// …, 95 at a* = b* = 0 and α = 1 through the table as `metamer separate` applies it, each tone
/// judged by `mediaRelativeLab` (media-relative CIELAB D50 of a tone C, M, Y, K, γ: the
/// profile's model, or a printer).
struct GreyRampNeutrality {
    int steps = 0;
    double meanAbsA = 0, meanAbsB = 0; ///< mean |a*|, |b*| over the ramp
    double maxAbsA = 0, maxAbsB = 0;
    double meanK = 0; ///< mean K of the ramp's tones
};
GreyRampNeutrality greyRampNeutrality(
    const Separator& separator,
    const std::function<std::array<double, 3>(const std::array<double, 5>&)>& mediaRelativeLab);

/// The ICC bytes of the default profile shipped with Metamer (built from the virtual printer).
const std::vector<unsigned char>& defaultProfileBytes();

} // namespace metamer
