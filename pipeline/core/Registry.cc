#include <metamer/core/Registry.h>

#include <algorithm>

namespace metamer {

size_t editDistance(const std::string& a, const std::string& b) {
    std::vector<size_t> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j)
        row[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        size_t diagonal = row[0];
        row[0] = i;
        for (size_t j = 1; j <= b.size(); ++j) {
            const size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
            diagonal = up;
        }
    }
    return row[b.size()];
}

std::string didYouMean(const std::string& given, const std::vector<std::string>& candidates) {
    size_t best = std::max<size_t>(2, given.size() / 3) + 1;
    std::string bestName;
    for (const auto& c : candidates) {
        const size_t d = editDistance(given, c);
        if (d < best) {
            best = d;
            bestName = c;
        }
    }
    return bestName.empty() ? "" : " (did you mean '" + bestName + "'?)";
}

} // namespace metamer
