// Tests of the built-in surface shaders (plugins/shaders/*): analytic values at chosen points,
// statistical properties of the noise, and every parameter error with its location.
#include <metamer/core/Error.h>
#include <metamer/core/Hash.h>
#include <metamer/io/SurfaceShader.h>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

using namespace metamer;
using nlohmann::json;

namespace {

const std::string kWhere = "scene.json: objects[0].shader";

std::unique_ptr<SurfaceShader> makeShader(const std::string& type, const std::string& params) {
    return SurfaceShaderRegistry::instance().create("shader", type, json::parse(params), kWhere);
}

/// The message of the InputError that creating the shader throws ("" and a failure if none).
std::string creationError(const std::string& type, const std::string& params) {
    try {
        makeShader(type, params);
    } catch (const InputError& e) {
        return e.what();
    }
    ADD_FAILURE() << type << " " << params << ": expected an InputError";
    return "";
}

#define EXPECT_CONTAINS(text, part)                                                                \
    EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

ShadeSample sampleAt(const glm::dvec3& printCoord, const glm::vec4& rgba,
                     const glm::dvec3& positionMm = glm::dvec3(0.0)) {
    ShadeSample s;
    s.positionMm = positionMm;
    s.printCoord = printCoord;
    s.rgba = rgba;
    return s;
}

glm::vec4 shadeOne(const SurfaceShader& shader, const ShadeSample& in) {
    ShadeSample s = in;
    shader.shade(&s, 1);
    return s.rgba;
}

void expectVec4Near(const glm::vec4& a, const glm::vec4& b, float tol = 1e-6f) {
    for (int i = 0; i < 4; ++i)
        EXPECT_NEAR(a[i], b[i], tol) << "channel " << i;
}

const glm::vec4 kMesh(0.2f, 0.4f, 0.6f, 0.8f);

/// Deterministic pseudo-random point in [lo, hi]^3.
glm::dvec3 randomPoint(int i, double lo, double hi, uint64_t seed = 1) {
    return glm::dvec3(lo + (hi - lo) * uniformAtVoxel(i, 0, 0, seed),
                      lo + (hi - lo) * uniformAtVoxel(i, 1, 0, seed),
                      lo + (hi - lo) * uniformAtVoxel(i, 2, 0, seed));
}

} // namespace

// ---- constant ---------------------------------------------------------------------------------

TEST(ConstantShader, ReplacesTheChannelsItIsGiven) {
    const auto all = makeShader("constant", R"({"rgba": [0.1, 0.2, 0.3, 0.4]})");
    expectVec4Near(shadeOne(*all, sampleAt({0.5, 0.5, 0.5}, kMesh)), {0.1f, 0.2f, 0.3f, 0.4f});
    const auto rgb = makeShader("constant", R"({"rgb": [1, 0, 1]})");
    expectVec4Near(shadeOne(*rgb, sampleAt({0.5, 0.5, 0.5}, kMesh)), {1, 0, 1, kMesh.a});
    const auto alpha = makeShader("constant", R"({"alpha": 0.25})");
    expectVec4Near(shadeOne(*alpha, sampleAt({0.5, 0.5, 0.5}, kMesh)),
                   {kMesh.r, kMesh.g, kMesh.b, 0.25f});
}

TEST(ConstantShader, ShadesEveryVoxelOfABatch) {
    const auto shader = makeShader("constant", R"({"alpha": 0})");
    std::vector<ShadeSample> batch;
    for (int i = 0; i < 100; ++i)
        batch.push_back(sampleAt(randomPoint(i, 0, 1), kMesh));
    shader->shade(batch.data(), batch.size());
    for (const auto& s : batch)
        expectVec4Near(s.rgba, {kMesh.r, kMesh.g, kMesh.b, 0});
}

TEST(ConstantShader, RefusesBadParameters) {
    std::string m = creationError("constant", R"({"alpah": 1})");
    EXPECT_CONTAINS(m, kWhere + ": unknown key 'alpah' (did you mean 'alpha'?)");
    m = creationError("constant", R"({})");
    EXPECT_CONTAINS(m, kWhere);
    EXPECT_CONTAINS(m, "needs");
    m = creationError("constant", R"({"rgba": [1, 1, 1]})");
    EXPECT_CONTAINS(m, kWhere + ".rgba: expected an array of 4 numbers in [0, 1]");
    m = creationError("constant", R"({"alpha": 1.5})");
    EXPECT_CONTAINS(m, kWhere + ".alpha: expected a number in [0, 1]");
    m = creationError("constant", R"({"alpha": "opaque"})");
    EXPECT_CONTAINS(m, kWhere + ".alpha: expected a finite number");
}

// ---- plane-cut --------------------------------------------------------------------------------

TEST(PlaneCutShader, PaperFigure10SkinIsClearAndWhiteBelowHalfX) {
    const auto shader = makeShader("plane-cut", R"({"rgb": [1, 1, 1], "alpha": 0})");
    expectVec4Near(shadeOne(*shader, sampleAt({0.49, 0.9, 0.1}, kMesh)), {1, 1, 1, 0});
    expectVec4Near(shadeOne(*shader, sampleAt({0.51, 0.9, 0.1}, kMesh)), kMesh);
    // Only x matters with the default axis.
    expectVec4Near(shadeOne(*shader, sampleAt({0.49, 0.0, 1.0}, kMesh)), {1, 1, 1, 0});
}

TEST(PlaneCutShader, PaperFigure10SkullIsClearAboveZ04) {
    const auto shader =
        makeShader("plane-cut", R"({"axis": "z", "position": 0.4, "side": "above", "alpha": 0})");
    expectVec4Near(shadeOne(*shader, sampleAt({0.1, 0.1, 0.41}, kMesh)),
                   {kMesh.r, kMesh.g, kMesh.b, 0});
    expectVec4Near(shadeOne(*shader, sampleAt({0.9, 0.9, 0.39}, kMesh)), kMesh);
}

TEST(PlaneCutShader, BelowAndAbovePartitionThePrint) {
    const auto below = makeShader("plane-cut", R"({"axis": "y", "position": 0.3, "alpha": 0})");
    const auto above =
        makeShader("plane-cut", R"({"axis": "y", "position": 0.3, "side": "above", "alpha": 0})");
    const glm::vec4 opaque(0.5f, 0.5f, 0.5f, 1.0f);
    std::vector<glm::dvec3> points = {{0.5, 0.3, 0.5}}; // on the plane itself
    for (int i = 0; i < 500; ++i)
        points.push_back(randomPoint(i, 0, 1));
    for (const auto& p : points) {
        const bool cutBelow = shadeOne(*below, sampleAt(p, opaque)).a == 0.0f;
        const bool cutAbove = shadeOne(*above, sampleAt(p, opaque)).a == 0.0f;
        EXPECT_NE(cutBelow, cutAbove) << "y = " << p.y;
        EXPECT_EQ(cutBelow, p.y < 0.3) << "y = " << p.y;
    }
}

TEST(PlaneCutShader, RgbOnlyKeepsAlphaAndAlphaOnlyKeepsRgb) {
    const auto rgb = makeShader("plane-cut", R"({"rgb": [0, 1, 0]})");
    expectVec4Near(shadeOne(*rgb, sampleAt({0.2, 0.5, 0.5}, kMesh)), {0, 1, 0, kMesh.a});
    const auto alpha = makeShader("plane-cut", R"({"alpha": 0.3})");
    expectVec4Near(shadeOne(*alpha, sampleAt({0.2, 0.5, 0.5}, kMesh)),
                   {kMesh.r, kMesh.g, kMesh.b, 0.3f});
}

TEST(PlaneCutShader, GeneralPlaneSelectsBySignedSide) {
    // n·p < d with n = (1, 1, 0), d = 1: the half-space x + y < 1.
    const auto shader =
        makeShader("plane-cut", R"({"normal": [1, 1, 0], "offset": 1, "alpha": 0})");
    for (int i = 0; i < 500; ++i) {
        const glm::dvec3 p = randomPoint(i, 0, 1);
        const bool cut = shadeOne(*shader, sampleAt(p, kMesh)).a == 0.0f;
        EXPECT_EQ(cut, p.x + p.y < 1.0) << p.x << " " << p.y;
    }
}

TEST(PlaneCutShader, AxisFormEqualsTheNormalForm) {
    // The plane y = 0.5 written as 2y = 1: a non-unit normal with a scaled offset.
    const auto axis = makeShader(
        "plane-cut", R"({"axis": "y", "position": 0.5, "side": "above", "rgb": [1, 0, 0]})");
    const auto normal = makeShader(
        "plane-cut", R"({"normal": [0, 2, 0], "offset": 1, "side": "above", "rgb": [1, 0, 0]})");
    for (int i = 0; i < 500; ++i) {
        const ShadeSample s = sampleAt(randomPoint(i, 0, 1), kMesh);
        expectVec4Near(shadeOne(*axis, s), shadeOne(*normal, s), 0.0f);
    }
}

TEST(PlaneCutShader, RefusesBadParameters) {
    struct Case {
        const char* params;
        std::string expected;
    };
    const std::vector<Case> cases = {
        {R"({"axis": "x", "normal": [1, 0, 0], "offset": 0.5, "alpha": 0})",
         kWhere + ": give either 'axis'/'position' or 'normal'/'offset', not both"},
        {R"({"position": 0.5, "offset": 0.5, "alpha": 0})", "not both"},
        {R"({"normal": [1, 0, 0], "alpha": 0})", kWhere + ": 'normal' and 'offset' go together"},
        {R"({"offset": 0.2, "alpha": 0})", kWhere + ": 'normal' and 'offset' go together"},
        {R"({"normal": [0, 0, 0], "offset": 0.2, "alpha": 0})",
         kWhere + ".normal: expected an array of 3 finite numbers, not all 0"},
        {R"({"normal": [1, 0], "offset": 0.2, "alpha": 0})", kWhere + ".normal: expected"},
        {R"({"normal": [1, "a", 0], "offset": 0.2, "alpha": 0})", kWhere + ".normal: expected"},
        {R"({"normal": [1, 0, 0], "offset": "half", "alpha": 0})",
         kWhere + ".offset: expected a finite number"},
        {R"({"postion": 0.5, "alpha": 0})",
         kWhere + ": unknown key 'postion' (did you mean 'position'?)"},
        {R"({"position": 1.5, "alpha": 0})", kWhere + ".position: expected a number in [0, 1]"},
        {R"({"position": -0.1, "alpha": 0})", kWhere + ".position: expected a number in [0, 1]"},
        {R"({"axis": "w", "alpha": 0})", kWhere + ".axis: expected \"x\", \"y\" or \"z\""},
        {R"({"axis": 0, "alpha": 0})", kWhere + ".axis: expected a string"},
        {R"({"side": "abov", "alpha": 0})",
         kWhere + ".side: expected \"below\" or \"above\", got \"abov\" (did you mean 'above'?)"},
        {R"({"side": 1, "alpha": 0})", kWhere + ".side: expected a string"},
        {R"({"axis": "x"})", kWhere + ": shader 'plane-cut' needs 'rgb' or 'alpha'"},
        {R"({"rgb": [1, 1, 1, 1]})", kWhere + ".rgb: expected an array of 3 numbers in [0, 1]"},
        {R"({"rgb": [1, 2, 1]})", kWhere + ".rgb: expected an array of 3 numbers in [0, 1]"},
        {R"({"alpha": 2})", kWhere + ".alpha: expected a number in [0, 1]"},
        {R"([1, 2])", kWhere + ": expected an object"},
    };
    for (const auto& c : cases)
        EXPECT_CONTAINS(creationError("plane-cut", c.params), c.expected);
}

// ---- gradient ---------------------------------------------------------------------------------

TEST(GradientShader, DefaultRampsAlphaFromOneToZeroAlongZAndKeepsColour) {
    const auto shader = makeShader("gradient", "{}");
    for (const double z : {0.0, 0.25, 0.5, 0.8, 1.0}) {
        const glm::vec4 out = shadeOne(*shader, sampleAt({0.3, 0.7, z}, kMesh));
        EXPECT_NEAR(out.a, 1.0 - z, 1e-6) << "z = " << z;
        EXPECT_EQ(glm::vec3(out), glm::vec3(kMesh));
    }
}

TEST(GradientShader, IsLinearBetweenFromAndToAndClampedOutside) {
    const auto shader = makeShader("gradient", R"({"axis": "x", "from": 0.2, "to": 0.6,
        "alpha_from": 0.2, "alpha_to": 0.8, "rgb_from": [1, 0, 0.5], "rgb_to": [0, 1, 0.5]})");
    const glm::vec4 atFrom(1, 0, 0.5f, 0.2f), atTo(0, 1, 0.5f, 0.8f);
    // The midpoint of the ramp is the average of its ends.
    expectVec4Near(shadeOne(*shader, sampleAt({0.4, 0.9, 0.9}, kMesh)), (atFrom + atTo) * 0.5f);
    // Clamped outside [from, to].
    expectVec4Near(shadeOne(*shader, sampleAt({0.0, 0.5, 0.5}, kMesh)), atFrom);
    expectVec4Near(shadeOne(*shader, sampleAt({0.2, 0.5, 0.5}, kMesh)), atFrom);
    expectVec4Near(shadeOne(*shader, sampleAt({0.6, 0.5, 0.5}, kMesh)), atTo);
    expectVec4Near(shadeOne(*shader, sampleAt({1.0, 0.5, 0.5}, kMesh)), atTo);
    // In between, the value at x is the linear interpolation with t = (x - from) / (to - from).
    for (int i = 0; i < 200; ++i) {
        const glm::dvec3 p = randomPoint(i, 0.2, 0.6);
        const float t = float((p.x - 0.2) / 0.4);
        expectVec4Near(shadeOne(*shader, sampleAt(p, kMesh)), atFrom + (atTo - atFrom) * t, 1e-5f);
    }
}

TEST(GradientShader, ReversedRangeRunsTheOtherWay) {
    const auto forward = makeShader("gradient", R"({"axis": "y", "from": 0.1, "to": 0.9})");
    const auto reversed = makeShader(
        "gradient", R"({"axis": "y", "from": 0.9, "to": 0.1, "alpha_from": 0, "alpha_to": 1})");
    for (int i = 0; i < 200; ++i) {
        const ShadeSample s = sampleAt(randomPoint(i, 0, 1), kMesh);
        EXPECT_NEAR(shadeOne(*forward, s).a, shadeOne(*reversed, s).a, 1e-6);
    }
}

TEST(GradientShader, EqualFromAndToIsAStep) {
    const auto shader = makeShader("gradient", R"({"from": 0.5, "to": 0.5})");
    EXPECT_EQ(shadeOne(*shader, sampleAt({0.5, 0.5, 0.499}, kMesh)).a, 1.0f);
    EXPECT_EQ(shadeOne(*shader, sampleAt({0.5, 0.5, 0.501}, kMesh)).a, 0.0f);
}

TEST(GradientShader, RefusesBadParameters) {
    struct Case {
        const char* params;
        std::string expected;
    };
    const std::vector<Case> cases = {
        {R"({"alpha_form": 1})",
         kWhere + ": unknown key 'alpha_form' (did you mean 'alpha_from'?)"},
        {R"({"rgb_from": [1, 1, 1]})", kWhere + ": 'rgb_from' and 'rgb_to' go together"},
        {R"({"rgb_to": [1, 1, 1]})", "'rgb_from' is missing"},
        {R"({"rgb_from": [1, 1], "rgb_to": [1, 1, 1]})",
         kWhere + ".rgb_from: expected an array of 3 numbers in [0, 1]"},
        {R"({"alpha_from": 2})", kWhere + ".alpha_from: expected a number in [0, 1]"},
        {R"({"alpha_to": -1})", kWhere + ".alpha_to: expected a number in [0, 1]"},
        {R"({"from": "0.5"})", kWhere + ".from: expected a finite number"},
        {R"({"to": 1.01})", kWhere + ".to: expected a number in [0, 1]"},
        {R"({"axis": "q"})", kWhere + ".axis: expected \"x\", \"y\" or \"z\""},
    };
    for (const auto& c : cases)
        EXPECT_CONTAINS(creationError("gradient", c.params), c.expected);
}

// ---- noise ------------------------------------------------------------------------------------

namespace {

/// With rgba_a = 0 and rgba_b = 1 every channel of the output is the mix fraction t.
std::unique_ptr<SurfaceShader> fractionShader(const std::string& extra = "") {
    return makeShader("noise", R"({"rgba_a": [0, 0, 0, 0], "rgba_b": [1, 1, 1, 1])" +
                                   (extra.empty() ? "" : ", " + extra) + "}");
}

float fractionAt(const SurfaceShader& shader, const glm::dvec3& mm) {
    return shadeOne(shader, sampleAt({0.5, 0.5, 0.5}, kMesh, mm)).r;
}

} // namespace

TEST(NoiseShader, MixesTheTwoColoursWithOneFractionInZeroOne) {
    const glm::vec4 a(0.8f, 0.1f, 0.1f, 0.3f), b(0.1f, 0.2f, 0.9f, 0.6f);
    const auto shader =
        makeShader("noise", R"({"rgba_a": [0.8, 0.1, 0.1, 0.3], "rgba_b": [0.1, 0.2, 0.9, 0.6]})");
    const auto fraction = fractionShader();
    int blended = 0;
    for (int i = 0; i < 2000; ++i) {
        const glm::dvec3 mm = randomPoint(i, -100, 100);
        const float t = fractionAt(*fraction, mm);
        ASSERT_GE(t, 0.0f);
        ASSERT_LE(t, 1.0f);
        blended += t > 0.0f && t < 1.0f;
        const glm::vec4 out = shadeOne(*shader, sampleAt({0.5, 0.5, 0.5}, kMesh, mm));
        expectVec4Near(out, a + (b - a) * t, 1e-5f);
    }
    // About 2w = 20% of the surface is a blend; the rest is one material or the other.
    EXPECT_GT(blended, 2000 * 0.1);
    EXPECT_LT(blended, 2000 * 0.3);
}

TEST(NoiseShader, IsDeterministicForEqualParametersAndBatchIndependent) {
    const auto first = fractionShader(R"("seed": 7)");
    const auto second = fractionShader(R"("seed": 7)");
    std::vector<ShadeSample> batch;
    for (int i = 0; i < 1000; ++i)
        batch.push_back(sampleAt({0, 0, 0}, kMesh, randomPoint(i, 0, 50)));
    std::vector<ShadeSample> copy = batch;
    first->shade(batch.data(), batch.size());
    for (size_t i = 0; i < copy.size(); i += 10)
        second->shade(&copy[i], 10); // other batching
    for (size_t i = 0; i < batch.size(); ++i)
        EXPECT_EQ(batch[i].rgba, copy[i].rgba) << i;
}

TEST(NoiseShader, AnotherSeedGivesAnotherPattern) {
    const auto seed0 = fractionShader();
    const auto seed1 = fractionShader(R"("seed": 1)");
    double meanDifference = 0;
    const int n = 4000;
    for (int i = 0; i < n; ++i) {
        const glm::dvec3 mm = randomPoint(i, 0, 200);
        meanDifference += std::fabs(fractionAt(*seed0, mm) - fractionAt(*seed1, mm)) / n;
    }
    // Independent patterns with bias 0.5 disagree (t = 0 vs 1) on about 40% of the surface.
    EXPECT_GT(meanDifference, 0.25);
}

TEST(NoiseShader, MeanMixFractionIsTheBias) {
    // 20000 samples over 80^3 cells of 5 mm: the sampling error of the mean is ~0.004 and the
    // tabulated distribution's ~0.006, so 0.025 is about 3.5 standard deviations.
    const int n = 20000;
    for (const int octaves : {1, 4, 9}) {
        for (const double bias : {0.2, 0.5, 0.85}) {
            const auto shader =
                fractionShader("\"bias\": " + std::to_string(bias) +
                               ", \"octaves\": " + std::to_string(octaves) + ", \"seed\": 3");
            double mean = 0;
            for (int i = 0; i < n; ++i)
                mean += fractionAt(*shader, randomPoint(i, 0, 400, 9)) / n;
            EXPECT_NEAR(mean, bias, 0.025) << "octaves " << octaves;
        }
    }
}

TEST(NoiseShader, BiasZeroAndOneGiveOneMaterial) {
    const auto none = fractionShader(R"("bias": 0)");
    const auto all = fractionShader(R"("bias": 1)");
    for (int i = 0; i < 500; ++i) {
        const glm::dvec3 mm = randomPoint(i, -50, 50);
        EXPECT_EQ(fractionAt(*none, mm), 0.0f);
        EXPECT_EQ(fractionAt(*all, mm), 1.0f);
    }
}

TEST(NoiseShader, NearbyPointsAreMoreAlikeThanFarOnes) {
    const auto shader = fractionShader(R"("scale": 5)");
    double near = 0, far = 0;
    const int n = 4000;
    for (int i = 0; i < n; ++i) {
        const glm::dvec3 p = randomPoint(i, 0, 200);
        const glm::dvec3 dir = glm::normalize(randomPoint(i, -1, 1, 5));
        const float t = fractionAt(*shader, p);
        near += std::fabs(t - fractionAt(*shader, p + 0.2 * dir)) / n; // 1/25 of a feature
        far += std::fabs(t - fractionAt(*shader, p + 50.0 * dir)) / n; // 10 features away
    }
    EXPECT_LT(near, 0.25 * far) << "near " << near << ", far " << far;
}

TEST(NoiseShader, FeaturesScaleWithScaleInMillimetres) {
    // scale is the lattice spacing in mm: the pattern at scale 10 is that at scale 5, doubled.
    const auto five = fractionShader(R"("scale": 5)");
    const auto ten = fractionShader(R"("scale": 10)");
    for (int i = 0; i < 500; ++i) {
        const glm::dvec3 mm = randomPoint(i, -40, 40);
        EXPECT_NEAR(fractionAt(*five, mm), fractionAt(*ten, 2.0 * mm), 1e-6);
    }
}

TEST(NoiseShader, UsesWorldMillimetresNotPrintCoordinates) {
    const auto shader = fractionShader();
    for (int i = 0; i < 200; ++i) {
        const glm::dvec3 mm = randomPoint(i, 0, 100);
        const float a = shadeOne(*shader, sampleAt({0, 0, 0}, kMesh, mm)).r;
        const float b = shadeOne(*shader, sampleAt(randomPoint(i, 0, 1, 4), kMesh, mm)).r;
        EXPECT_EQ(a, b);
    }
}

TEST(NoiseShader, RefusesBadParameters) {
    const std::string ab = R"("rgba_a": [1, 0, 0, 1], "rgba_b": [0, 0, 1, 1])";
    struct Case {
        std::string params;
        std::string expected;
    };
    const std::vector<Case> cases = {
        {R"({"rgba_a": [1, 0, 0, 1]})", kWhere + ": shader 'noise' needs 'rgba_a' and 'rgba_b'"},
        {"{" + ab + R"(, "octave": 3})",
         kWhere + ": unknown key 'octave' (did you mean 'octaves'?)"},
        {R"({"rgba_a": [1, 0, 0], "rgba_b": [0, 0, 1, 1]})",
         kWhere + ".rgba_a: expected an array of 4 numbers in [0, 1]"},
        {R"({"rgba_a": [1, 0, 0, 1], "rgba_b": [0, 0, 1, 3]})",
         kWhere + ".rgba_b: expected an array of 4 numbers in [0, 1]"},
        {"{" + ab + R"(, "octaves": 0})", kWhere + ".octaves: expected an integer in [1, 12]"},
        {"{" + ab + R"(, "octaves": 13})", kWhere + ".octaves: expected an integer in [1, 12]"},
        {"{" + ab + R"(, "octaves": 2.5})", kWhere + ".octaves: expected an integer"},
        {"{" + ab + R"(, "seed": "x"})", kWhere + ".seed: expected an integer"},
        {"{" + ab + R"(, "seed": 0.5})", kWhere + ".seed: expected an integer"},
        {"{" + ab + R"(, "scale": 0})", kWhere + ".scale: expected a positive number (mm)"},
        {"{" + ab + R"(, "scale": -2})", kWhere + ".scale: expected a positive number (mm)"},
        {"{" + ab + R"(, "scale": [5]})", kWhere + ".scale: expected a finite number"},
        {"{" + ab + R"(, "bias": 1.2})", kWhere + ".bias: expected a number in [0, 1]"},
    };
    for (const auto& c : cases)
        EXPECT_CONTAINS(creationError("noise", c.params), c.expected);
    // Integral numbers are integers, whatever their JSON spelling.
    EXPECT_NO_THROW(makeShader("noise", "{" + ab + R"(, "octaves": 3.0, "seed": -5})"));
}
