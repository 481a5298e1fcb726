// A program that uses Metamer's installed library through its documented API: the virtual
// printer (docs/virtual-printer.md) and, where linked with Metamer::plugins, the mesh readers.
//
//   consumer version                 the library's version and its default printer's name
//   consumer measure C M Y K G ...   per patch (tones 0..100, as in a .ti1), one line:
//                                    X Y Z L* a* b* α, formatted as `metamer simulate` writes
//   consumer mesh FILE               "TRIANGLES VERTICES" summed over the file's parts
#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Version.h>
#include <metamer/halftone/Printer.h>
#include <metamer/io/MeshReader.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>

int main(int argc, char** argv) {
    try {
        if (argc == 2 && !std::strcmp(argv[1], "version")) {
            std::printf("%s %s\n", metamer::kVersion, metamer::defaultPrinter().name.c_str());
            return 0;
        }
        if (argc >= 2 && !std::strcmp(argv[1], "measure") && (argc - 2) % 5 == 0) {
            const metamer::VirtualPrinter printer;
            for (int i = 2; i < argc; i += 5) {
                std::array<double, 5> cmykg{};
                for (int k = 0; k < 5; ++k)
                    cmykg[size_t(k)] = std::atof(argv[i + k]) / 100.0;
                const metamer::PatchMeasurement m = printer.measure(cmykg);
                std::printf("%.4f %.4f %.4f %.4f %.4f %.4f %.5f\n", m.xyz[0], m.xyz[1], m.xyz[2],
                            m.lab[0], m.lab[1], m.lab[2], m.alpha);
            }
            return 0;
        }
        if (argc == 3 && !std::strcmp(argv[1], "mesh")) {
#ifdef CONSUMER_HAS_PLUGINS
            size_t triangles = 0, vertices = 0;
            for (const metamer::MeshPart& part : metamer::readMesh(argv[2])) {
                triangles += part.triangles.size();
                vertices += part.positions.size();
            }
            std::printf("%zu %zu\n", triangles, vertices);
            return 0;
#else
            std::fprintf(stderr, "consumer: built without Metamer::plugins\n");
            return 3;
#endif
        }
        std::fprintf(stderr, "usage: consumer version | measure C M Y K G ... | mesh FILE\n");
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "consumer: %s\n", e.what());
        return 1;
    }
}
