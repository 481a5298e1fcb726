// excerpt(): what a message may quote of a file.
#include <metamer/core/Error.h>

#include <gtest/gtest.h>

namespace metamer {
namespace {

TEST(Excerpt, KeepsShortTextAndEscapesControlBytes) {
    EXPECT_EQ(excerpt("Tree_float_5_4_3"), "Tree_float_5_4_3");
    EXPECT_EQ(excerpt(std::string("a\nb\0c\\", 6)), "a\\x0ab\\x00c\\\\");
    EXPECT_EQ(excerpt("Würfel"), "Würfel"); // valid UTF-8 stays
    EXPECT_EQ(excerpt("a\xc3"), "a\\xc3");  // a cut sequence is escaped
    EXPECT_EQ(excerpt("\xff\xfe"), "\\xff\\xfe");
}

TEST(Excerpt, CutsLongTextAndSaysHowLongItWas) {
    const std::string big(1400000, 'x');
    const std::string e = excerpt(big, 20);
    EXPECT_EQ(e, std::string(20, 'x') + "… (1400000 bytes)");
    // A multi-byte character is never split at the limit.
    EXPECT_EQ(excerpt("abcü", 4), "abc… (5 bytes)");
}

} // namespace
} // namespace metamer
