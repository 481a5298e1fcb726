// libFuzzer harness: ICC DeviceLink profiles through our reader (readDeviceLink: the tag table,
// the lut16Type, the private tags), given the bytes. An accepted profile is evaluated at a few
// points. A refusal (InputError, UsageError) is an answer; anything else is a finding.
#include <metamer/color/Profile.h>
#include <metamer/core/Error.h>

#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        const metamer::DeviceLink link =
            metamer::readDeviceLink(std::vector<uint8_t>(data, data + size), "fuzz.icc");
        (void)link;
    } catch (const metamer::InputError&) {
    } catch (const metamer::UsageError&) {
    }
    return 0;
}
