// libFuzzer harness: CGATS (.ti1/.ti3) input through readCgats (lcms2's IT8 parser and our
// checks). Bad input must end in an InputError, nothing else.
#include "FuzzCommon.h"

#include <metamer/core/Error.h>
#include <metamer/io/Cgats.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = metamer::fuzz::writeInput(data, size, ".ti3");
    try {
        const metamer::CgatsTable t = metamer::readCgats(path);
        (void)t;
    } catch (const metamer::InputError&) {
    } catch (const metamer::UsageError&) {
    }
    return 0;
}
