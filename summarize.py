"""Table of all results/*.json (+ mean average precision from the saved distance matrices)."""
import glob, json, os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
HERE = os.path.dirname(os.path.abspath(__file__))

def labels_of(ds):
    import re
    folder, pattern = {"bandai2": ("/work/shared/bvh/bandai2_classes", r"dataset-2_([^_]+)_"),
                       "bandai1": ("/work/shared/bvh/bandai1", r"dataset-1_([^_]+)_")}[ds]
    files = sorted(glob.glob(os.path.join(folder, "*.bvh")))
    return [re.search(pattern, os.path.basename(f)).group(1) for f in files]

def mean_ap(D, labels):
    labels = np.array(labels); n = len(labels); aps = []
    for i in range(n):
        order = [j for j in np.argsort(D[i], kind="stable") if j != i]
        rel = labels[order] == labels[i]
        hits = np.cumsum(rel)
        aps.append(np.sum(hits[rel] / (np.flatnonzero(rel) + 1)) / rel.sum())
    return float(np.mean(aps))

rows = {}
for f in sorted(glob.glob(os.path.join(HERE, "results", "*.json"))):
    r = json.load(open(f))
    D = np.load(f[:-5] + ".npy")
    r["map"] = mean_ap(D, labels_of(r["dataset"]))
    rows.setdefault(r["config"], {})[r["dataset"]] = r
print(f"| config | bandai2 1-NN | bandai1 1-NN | bandai2 mAP | bandai1 mAP | ms/pair b2 | ms/pair b1 |")
print("|---|---|---|---|---|---|---|")
def key(c):
    return (c.split(":")[0], c)
for c in sorted(rows, key=key):
    b2, b1 = rows[c].get("bandai2"), rows[c].get("bandai1")
    fmt = lambda r, k, s: (s % r[k]) if r else "-"
    print(f"| {c} | {fmt(b2,'accuracy','%.3f')} | {fmt(b1,'accuracy','%.3f')} | {fmt(b2,'map','%.3f')} | "
          f"{fmt(b1,'map','%.3f')} | {1000*b2['seconds_per_pair'] if b2 else 0:.1f} | {1000*b1['seconds_per_pair'] if b1 else 0:.1f} |")
