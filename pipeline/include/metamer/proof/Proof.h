/// @file Proof.h
/// @brief `metamer proof`: a physically based soft proof of a print (docs/proof.md). The material
/// arrangement (material.vdb or material slice stack) is rendered by spectral volumetric path
/// tracing (proof/Transport.h) with the optical constants of the virtual printer
/// (proof/ProofOptics.h), under one of two lights, by an orthographic camera.
///
/// - **front**: a distant disc light of D65 (angular radius 20°, centred 35° above the view
///   direction, on the camera's side) and a white Lambertian backdrop (reflectance 1) behind
///   the part, facing the camera. The light's radiance is set so that a perfect white diffuser
///   facing the camera renders as exactly 1.0: the backdrop, where unshadowed, is one.
/// - **back**: the backdrop is instead a D65 light box with a checker pattern (radiance 1 on
///   its light squares, 0 on the dark ones; squares of 1/8 of the part's largest projected
///   extent) and there is no other light: the light squares seen directly render as 1.0.
///
/// Each path carries one of the 31 bands (400–700 nm), stratified over a pixel's samples; its
/// radiance factor is weighted by D65 · CIE 1931 2° and the pixel's mean XYZ is turned into
/// white-balanced linear sRGB (white = 1), then encoded with the sRGB curve into an 8-bit PNG.
/// Direct lighting is sampled at every diffuse event outside the media (matte surface
/// reflections and exits, the backdrop); paths are at most `maxBounces` diffuse events long.
///
/// Deterministic: sample s of pixel (x, y) uses PathRng(seed, y · W + x, s), and pixels are
/// summed in sample order, so the image is the same for any thread count.
#pragma once

#include <metamer/halftone/Printer.h>
#include <metamer/proof/Transport.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace metamer {

enum class ProofView { Front, Side, Top, Iso };
enum class ProofLight { Front, Back, Environment };

/// "front", "side", "top", "iso" / "front", "back"; UsageError with the choices otherwise
/// (an environment is named by its file, see readEnvironmentMap).
ProofView proofViewFromName(const std::string& name);
ProofLight proofLightFromName(const std::string& name);

/// An equirectangular (latitude–longitude) environment of linear sRGB radiance. Direction d
/// (z up) is looked up at column u = 0.5 − atan2(d.y, d.x) / 2π (the middle column is +x,
/// u = 0.25 is +y: left to right turns clockwise seen from above, as a panorama does), row
/// v = acos(d.z) / π (row 0 the zenith), nearest pixel. Values are radiance in the proof's
/// units: a uniform map of 1 lights a white diffuser to exactly 1.0.
struct EnvironmentMap {
    std::string path;
    int width = 0, height = 0;
    std::vector<float> rgb; ///< 3 per pixel, row 0 at the top
    glm::dvec3 at(const glm::dvec3& direction) const;
};

/// Reads an environment map (any format OpenImageIO reads: Radiance .hdr, OpenEXR, …; its
/// first three channels as linear RGB). InputError naming the file if it cannot be read, has
/// fewer than three channels, or holds a value that is negative or not finite.
EnvironmentMap readEnvironmentMap(const std::string& path);

struct ProofSettings {
    int width = 512, height = 512;
    int samplesPerPixel = 64;
    uint64_t seed = 1;
    ProofView view = ProofView::Front;
    ProofLight light = ProofLight::Front;
    SurfaceFinish finish = SurfaceFinish::Matte;
    int maxBounces = 8;                ///< diffuse events per path (surface and backdrop)
    uint32_t maxCollisions = 1u << 20; ///< scattering events per kernel call before truncation
    /// The camera and the front light turned about the vertical axis (+z) through the part's
    /// centre, degrees, counter-clockwise seen from above (a turntable frame).
    double azimuthDeg = 0.0;
    /// Frame the part so that it fits at any azimuth (the same scale in every turntable frame)
    /// rather than fitting this view's projection.
    bool turntableFraming = false;
    /// Progressive rendering when > 0: a pixel takes passes of samplesPerPixel samples (at
    /// least 4) until its relative noise (the standard error of its luminance, from the
    /// spread of its passes' means, / max(Y, 0.05)) is at most targetNoise, or it has
    /// maxSamplesPerPixel (rounded down to whole passes, at least 2). The rule reads only the
    /// pixel's own samples, so the image is the same for any thread count.
    double targetNoise = 0.0;
    int maxSamplesPerPixel = 4096;
    /// The light when light == Environment: the map surrounds the scene at infinity, no
    /// backdrop; paths count it where they leave (no direct sampling of the map).
    std::shared_ptr<const EnvironmentMap> environment;
};

/// Throws UsageError for sizes outside 1..16384 per side (and 2^26 pixels in all), sample
/// counts outside 1..65536 (maxSamplesPerPixel too, and at least two passes when
/// progressive), a target noise that is negative or not finite, or maxBounces < 1.
void validateProofSettings(const ProofSettings& settings);

/// The rendered proof.
struct ProofImage {
    int width = 0, height = 0;
    std::vector<float> linearRgb;     ///< 3 per pixel, row 0 at the top; white diffuser = 1
    std::vector<float> standardError; ///< per pixel: standard error of its luminance Y
    /// Summary of standardError: mean, largest, and the mean relative error (SE / max(Y, 0.05)).
    double meanStandardError = 0, maxStandardError = 0, meanRelativeError = 0;
    double maxRelativeError = 0; ///< the largest SE / max(Y, 0.05)
    double meanSamplesPerPixel = 0;
    int maxSamplesTaken = 0; ///< the most samples any pixel took
    /// Progressive: the fraction of pixels that reached the target noise (1 otherwise).
    double convergedFraction = 1.0;
    uint64_t paths = 0;      ///< samples traced (all pixels)
    uint64_t collisions = 0; ///< scattering events in media, all paths
    uint64_t truncated = 0;  ///< paths cut at the collision limit
    /// sRGB-encoded 8-bit RGBA (alpha 255), row 0 at the top.
    std::vector<uint8_t> rgba8() const;
};

/// Renders the volume. Uses tbb's threads; the result does not depend on their number.
ProofImage renderProof(const OpticalVolume& volume, const ProofSettings& settings);

/// The output paths of a turntable of `frames` views: FILE.png → FILE-000.png, FILE-001.png,
/// … (the stem, a dash, the frame number in at least three digits, the extension). Throws
/// UsageError for frames outside 1..360.
std::vector<std::string> turntablePaths(const std::string& output, int frames);

/// A turntable: frame i is the settings' view turned by azimuthDeg + 360 · i / frames about
/// the vertical axis, framed to fit at every azimuth; every frame with the settings' seed.
std::vector<ProofImage> renderTurntable(const OpticalVolume& volume, const ProofSettings& settings,
                                        int frames);

/// The proof of the print's own white: a 40 × 40 × 4 mm block of `white` (index n,
/// anisotropy g), rendered front-lit with the settings' finish and seed at 4 × 4 pixels and
/// 31 · 128 samples; the mean linear sRGB of the middle 2 × 2 pixels (a standard error of
/// about 0.3 %). What `--relative` divides by.
glm::dvec3 proofOfWhite(const ProofMedium& white, double refractiveIndex, double anisotropy,
                        const ProofSettings& settings);

/// Makes an absolute proof relative to a white (linear sRGB, per channel: the media-relative
/// rendering of colour management, done as a von Kries scaling in linear sRGB). The standard
/// errors are divided by the white's luminance. Throws Error for a white with a channel ≤ 0.
void makeRelative(ProofImage& image, const glm::dvec3& white);

/// How readOpticalVolume read its input.
struct OpticalReadInfo {
    glm::ivec3 fineDims{0};        ///< the input's voxels
    glm::dvec3 fineVoxelSize{0.0}; ///< mm
    glm::ivec3 stride{1};          ///< point-sampling stride per axis (1: every voxel)
    bool job = false;              ///< read from a GrabCAD job (.gcvf or job folder)
};

/// Reads a material arrangement and turns it into an OpticalVolume: a material volume
/// (material.vdb or slice-stack folder, export/MaterialStack.h) or a finished GrabCAD job
/// (`.gcvf` or job folder, export/GcvfReader.h: its layers read back through the materials'
/// display colours, at the job's voxel size, 25.4/dpi × layer thickness, its padding layers
/// left out). Every material of its table is looked up by name in the printer description
/// (halftone/Printer.h) and takes the optics of its role. The printer is `printer` if given,
/// else the one the halftoner recorded in the volume's (or job's) metadata ("printer"), else
/// defaultPrinter().
///
/// Memory: one byte a voxel of the result, plus a slice per thread while reading. An input of
/// more than `maxVoxels` voxels is point-sampled: each axis keeps every stride-th voxel (its
/// middle one), strides chosen as the smallest that fit, by a common target pitch (so coarse
/// voxels approach cubes); only the slices sampled are read. This keeps the materials'
/// fractions in expectation but not the halftone's fine structure (docs/proof.md).
///
/// InputError naming the file for an unreadable input, a layer with an unknown colour, a
/// material the printer does not know or one without an optical role (support).
OpticalVolume readOpticalVolume(const std::string& path, const Printer* printer,
                                const ProofOptics& optics, uint64_t maxVoxels = 1ull << 30,
                                OpticalReadInfo* readInfo = nullptr);

/// What proofToPng did.
struct ProofFileResult {
    ProofImage image;         ///< the proof (relative if asked)
    OpticalReadInfo read;     ///< how the input was read (its stride over the budget)
    glm::dvec3 white{1.0};    ///< the print's white it was made relative to (else 1)
    double renderSeconds = 0; ///< the path tracing alone
};

/// The whole proof of one input to one PNG: readOpticalVolume (a finished job, .gcvf or
/// folder, a material.vdb or a slice stack), renderProof, with `relative` makeRelative by
/// proofOfWhite of the optics' white, and writeProofPng (atomic: on any error no PNG). This is
/// what `metamer print --proof FILE.png` calls on the job it has just written, with the
/// printer it printed for.
ProofFileResult proofToPng(const std::string& input, const std::string& output,
                           const Printer* printer, const ProofOptics& optics,
                           const ProofSettings& settings, bool relative = false,
                           uint64_t maxVoxels = 1ull << 30);

/// Writes the image as an 8-bit RGBA PNG, atomically (no partial file on failure).
void writeProofPng(const ProofImage& image, const std::string& path);

} // namespace metamer
