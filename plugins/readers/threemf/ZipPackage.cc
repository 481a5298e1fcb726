#include "ZipPackage.h"

#include <metamer/core/Error.h>

#include <zip.h>

#include <algorithm>

namespace metamer {
namespace threemf {

ZipPackage::ZipPackage(const std::string& path, ZipLimits limits) : mPath(path), mLimits(limits) {
    int code = 0;
    // ZIP_CHECKCONS: the central directory must agree with the local headers, which is where a
    // truncated or spliced archive shows.
    mZip = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
    if (!mZip) {
        zip_error_t error;
        zip_error_init_with_code(&error, code);
        const std::string why = zip_error_strerror(&error);
        zip_error_fini(&error);
        throw InputError("read mesh: " + path +
                         ": not a readable zip archive (a 3MF file is one); it is truncated or "
                         "damaged (libzip: " +
                         why + ")");
    }
}

ZipPackage::~ZipPackage() {
    if (mZip) zip_discard(mZip);
}

std::string ZipPackage::find(const std::string& partName) const {
    std::string name = partName;
    while (!name.empty() && name[0] == '/')
        name.erase(0, 1);
    if (name.empty()) return {};
    zip_int64_t index = zip_name_locate(mZip, name.c_str(), 0);
    if (index < 0) index = zip_name_locate(mZip, name.c_str(), ZIP_FL_NOCASE);
    if (index < 0) return {};
    const char* entry = zip_get_name(mZip, zip_uint64_t(index), 0);
    return entry ? std::string(entry) : std::string();
}

std::string ZipPackage::read(const std::string& entryName) {
    const std::string where = "read mesh: " + mPath + ": archive entry '" + entryName + "': ";
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat(mZip, entryName.c_str(), 0, &st) != 0 || !(st.valid & ZIP_STAT_SIZE))
        throw InputError(where + "cannot be read (" + zip_strerror(mZip) + ")");
    const uint64_t size = st.size;
    if (size > mLimits.maxEntryBytes)
        throw InputError(where + "expands to " + std::to_string(size) +
                         " bytes, more than the limit of " + std::to_string(mLimits.maxEntryBytes) +
                         " (a zip bomb?)");
    if ((st.valid & ZIP_STAT_COMP_SIZE) && size > mLimits.ratioFloorBytes &&
        double(size) > mLimits.maxRatio * double(std::max<uint64_t>(st.comp_size, 1)))
        throw InputError(
            where + "expands " +
            std::to_string(uint64_t(double(size) / double(std::max<uint64_t>(st.comp_size, 1)))) +
            " times (" + std::to_string(st.comp_size) + " → " + std::to_string(size) +
            " bytes), more than the limit of " + std::to_string(int(mLimits.maxRatio)) +
            " (a zip bomb?)");
    if (mTotal + size > mLimits.maxTotalBytes)
        throw InputError(where + "the archive expands to more than " +
                         std::to_string(mLimits.maxTotalBytes) + " bytes in all (a zip bomb?)");
    zip_file_t* file = zip_fopen(mZip, entryName.c_str(), 0);
    if (!file) throw InputError(where + "cannot be opened (" + zip_strerror(mZip) + ")");
    std::string out(size_t(size), '\0');
    uint64_t got = 0;
    while (got < size) {
        const zip_int64_t n = zip_fread(file, out.data() + got, size - got);
        if (n < 0) {
            const std::string why = zip_error_strerror(zip_file_get_error(file));
            zip_fclose(file);
            throw InputError(where + "is damaged or truncated (libzip: " + why + ")");
        }
        if (n == 0) break;
        got += uint64_t(n);
    }
    char extra;
    const bool longer = got == size && zip_fread(file, &extra, 1) > 0;
    zip_fclose(file);
    if (got != size || longer)
        throw InputError(where + "holds a different number of bytes than its header says (" +
                         std::to_string(size) + "); the archive is damaged");
    mTotal += size;
    return out;
}

} // namespace threemf
} // namespace metamer
