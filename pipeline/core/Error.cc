#include <metamer/core/Error.h>

#include <cstdio>

namespace metamer {

namespace {

// Length of the valid UTF-8 sequence starting at s[i] (0 if it is not one).
size_t utf8Length(std::string_view s, size_t i) {
    const auto b = static_cast<unsigned char>(s[i]);
    size_t n = b >= 0xf0 && b <= 0xf4 ? 4 : b >= 0xe0 ? 3 : b >= 0xc2 && b < 0xe0 ? 2 : 0;
    if (b >= 0xf5) n = 0;
    if (n == 0 || i + n > s.size()) return 0;
    for (size_t k = 1; k < n; ++k)
        if ((static_cast<unsigned char>(s[i + k]) & 0xc0) != 0x80) return 0;
    return n;
}

} // namespace

std::string excerpt(std::string_view text, size_t maxBytes) {
    std::string out;
    size_t i = 0;
    for (; i < text.size() && i < maxBytes;) {
        const auto c = static_cast<unsigned char>(text[i]);
        if (c >= 0x20 && c < 0x7f && c != '\\') {
            out += char(c);
            ++i;
        } else if (c == '\\') {
            out += "\\\\";
            ++i;
        } else if (const size_t n = c >= 0x80 ? utf8Length(text, i) : 0; n) {
            if (i + n > maxBytes) break;
            out.append(text.substr(i, n));
            i += n;
        } else {
            char hex[8];
            std::snprintf(hex, sizeof hex, "\\x%02x", unsigned(c));
            out += hex;
            ++i;
        }
    }
    if (i < text.size()) out += "… (" + std::to_string(text.size()) + " bytes)";
    return out;
}

} // namespace metamer
