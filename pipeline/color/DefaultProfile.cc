// The default profile, embedded in the library so every binary finds it without a data path.
// data/default.icc is the profile itself (built from the virtual printer, see docs/color.md);
// data/default_icc.inc is its bytes as a C initialiser list, regenerated from it by
// bench/color/embed_default_profile.py. A test checks that the two agree.
#include <metamer/color/Separator.h>

namespace metamer {

namespace {
const unsigned char kDefaultProfile[] = {
#include "data/default_icc.inc"
};
} // namespace

const std::vector<unsigned char>& defaultProfileBytes() {
    static const std::vector<unsigned char> bytes(std::begin(kDefaultProfile),
                                                  std::end(kDefaultProfile));
    return bytes;
}

} // namespace metamer
