// libFuzzer harness: printer descriptions (JSON) through readPrinter. A refusal (InputError,
// UsageError) is an answer; anything else is a finding.
#include "FuzzCommon.h"

#include <metamer/core/Error.h>
#include <metamer/halftone/Printer.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = metamer::fuzz::writeInput(data, size, ".json");
    try {
        const metamer::Printer printer = metamer::readPrinter(path);
        (void)printer;
    } catch (const metamer::InputError&) {
    } catch (const metamer::UsageError&) {
    }
    return 0;
}
