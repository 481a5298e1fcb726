// libFuzzer harness: scene JSON through readScene (objects, transforms, shaders checked against
// the shader plugins' parameters). A refusal (InputError, UsageError) is an answer; anything
// else that ends the process, a sanitizer report, a leak or a hang is a finding.
#include "FuzzCommon.h"

#include <metamer/core/Error.h>
#include <metamer/io/Scene.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = metamer::fuzz::writeInput(data, size, ".json");
    try {
        const metamer::Scene scene = metamer::readScene(path);
        // What was read must write back (sceneJson is readScene's inverse).
        (void)metamer::sceneJson(scene, metamer::fuzz::folder());
    } catch (const metamer::InputError&) {
    } catch (const metamer::UsageError&) {
    }
    return 0;
}
