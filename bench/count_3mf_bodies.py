# Independent oracle for tests/io/TestThreeMfReader.cc: bodies (build items) and triangles (components
# expanded, support/other objects skipped) of 3MF files, with Python's zipfile and ElementTree only.
#   python3 bench/count_3mf_bodies.py tests/data/formats/3mf/*/*.3mf
import sys, zipfile, xml.etree.ElementTree as ET, posixpath
for path in sys.argv[1:]:
    try:
        z = zipfile.ZipFile(path)
        rels = ET.fromstring(z.read('_rels/.rels'))
        target = [r.get('Target') for r in rels if r.get('Type','').endswith('/3dmodel')][0].lstrip('/')
        names = {n.lower(): n for n in z.namelist()}
        models = {}
        def model(name):
            name = name.lstrip('/')
            if name not in models:
                root = ET.fromstring(z.read(names[name.lower()]))
                objs = {}
                for res in root:
                    if res.tag.endswith('resources'):
                        for o in res:
                            if o.tag.endswith('}object'):
                                objs[o.get('id')] = o
                models[name] = (root, objs)
            return models[name]
        def tris(mname, oid, depth=0):
            root, objs = model(mname)
            o = objs[oid]
            if o.get('type') in ('support', 'other'): return 0
            n = 0
            for c in o:
                if c.tag.endswith('}mesh'):
                    for t in c:
                        if t.tag.endswith('}triangles'): n += len(list(t))
                if c.tag.endswith('}components'):
                    for comp in c:
                        p = [v for k, v in comp.attrib.items() if k.endswith('}path')]
                        n += tris(p[0] if p else mname, comp.get('objectid'), depth + 1)
            return n
        root, objs = model(target)
        items = [i for b in root if b.tag.endswith('build') for i in b]
        out = []
        for it in items:
            oid = it.get('objectid')
            out.append((objs[oid].get('name') or 'object ' + oid, tris(target, oid)))
        print(path.split('/')[-1], len(out), sum(n for _, n in out), out if len(out) < 8 else out[:8])
    except Exception as e:
        print(path.split('/')[-1], 'ERROR', type(e).__name__, e)
