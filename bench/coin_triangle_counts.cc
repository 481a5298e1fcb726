// Independent oracle for tests/io/TestVrmlReader.cc: triangles of VRML97 files as Coin3D 4.0 makes
// them (SoDB::readAll, then SoCallbackAction triangle callbacks). Not built by CMake; needs
// Debian libcoin-dev:  g++ -O1 bench/coin_triangle_counts.cc -lCoin -o coin_counts
// (Coin crashed on hostile files, which is why the reader is not built on it:
// docs/mesh-formats.md.)
#include <Inventor/SoDB.h>
#include <Inventor/SoInput.h>
#include <Inventor/SoPrimitiveVertex.h>
#include <Inventor/actions/SoCallbackAction.h>
#include <Inventor/errors/SoDebugError.h>
#include <Inventor/errors/SoReadError.h>
#include <Inventor/nodes/SoSeparator.h>
#include <cstdio>
static unsigned long tris = 0;
static void tri(void*, SoCallbackAction*, const SoPrimitiveVertex*, const SoPrimitiveVertex*,
                const SoPrimitiveVertex*) {
    ++tris;
}
static void err(const SoError* e, void*) {
    fprintf(stderr, "  coin: %s\n", e->getDebugString().getString());
}
int main(int argc, char** argv) {
    SoDB::init();
    SoReadError::setHandlerCallback(err, nullptr);
    SoDebugError::setHandlerCallback(err, nullptr);
    for (int a = 1; a < argc; ++a) {
        SoInput in;
        if (!in.openFile(argv[a])) {
            printf("OPENFAIL %s\n", argv[a]);
            continue;
        }
        SoSeparator* root = SoDB::readAll(&in);
        if (!root) {
            printf("FAIL %s\n", argv[a]);
            continue;
        }
        root->ref();
        tris = 0;
        SoCallbackAction cb;
        cb.addTriangleCallback(SoNode::getClassTypeId(), tri, nullptr);
        cb.apply(root);
        printf("OK %s: children %d tris %lu\n", argv[a], root->getNumChildren(), tris);
        root->unref();
    }
}
