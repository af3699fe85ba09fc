#!/usr/bin/env python3
"""probe.py PATIENT.json [--r2] [--diff]: the three Mooney-Rivlin easy views at
refinement 1 (Fig. 19 35 N 3e6, Fig. 16 28 N 4e6, 52 N 4e6), their residuals, the
largest, R = (v52 - v0)/(v28 - v0) (v0 = -1.767 cm, the zero-load view); --r2: Fig. 19
at refinement 2 and its change; --diff: the relative difference (%) of the blade
angle, difficult against easy, at 52 N, 3e6 and 4e6 (nan: a run failed to converge).
Runs `larynx simulate` (env LARYNX, default target/release/larynx) on PT threads (default 2)."""
import sys, json, subprocess, csv, os, tempfile, math
from concurrent.futures import ThreadPoolExecutor
LARYNX = os.environ.get("LARYNX", "target/release/larynx")
def run(patient, E, F, refine=1, case="easy"):
    d = tempfile.mkdtemp(prefix="probe-")
    cmd = ["nice","-n","10",LARYNX,"simulate","--patient",patient,"--refine",str(refine),"--material","mooney-rivlin",
           "--stiffness",str(E),"--peak-force",str(F),"--case",case,"--no-figures","--out",d]
    rc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if rc.returncode != 0:
        subprocess.run(["rm","-rf",d])
        return float("nan"), float("nan"), float("nan"), False
    rows = list(csv.DictReader(open(os.path.join(d,"timeseries.csv"))))
    r11 = [r for r in rows if abs(float(r["time_s"])-11)<1e-9][0]
    r0 = rows[0]
    conv = all(r["converged"]=="true" for r in rows)
    subprocess.run(["rm","-rf",d])
    return float(r11["view_m"])*100, math.degrees(float(r11["blade_angle_rad"])), float(r0["view_m"])*100, conv
def probe(patient, r2=False, diff=False):
    jobs = [(3e6,35,1,"easy"),(4e6,28,1,"easy"),(4e6,52,1,"easy")]
    if diff: jobs += [(3e6,52,1,"easy"),(3e6,52,1,"difficult"),(4e6,52,1,"difficult")]
    if r2: jobs += [(3e6,35,2,"easy")]
    with ThreadPoolExecutor(int(os.environ.get("PT","2"))) as ex:
        res = list(ex.map(lambda j: run(patient,*j), jobs))
    v19,v16,v52 = res[0][0],res[1][0],res[2][0]
    v0 = -1.7671393823629863
    R = (v52-v0)/(v16-v0)
    rs = [v19-1.59, v16-0.10, v52-2.0]
    out = dict(v19=v19,v16=v16,v52=v52,res=rs,max=max(abs(x) for x in rs),R=R,conv=all(r[3] for r in res))
    if diff:
        a3e,a3d,a4d = res[4-1][1],res[4][1],res[5][1]
        a4e = res[2][1]
        out["diff3"] = 100*(a3d-a3e)/a3e; out["diff4"]=100*(a4d-a4e)/a4e
        out["ang"]=(a3e,a3d,a4e,a4d)
    if r2:
        out["v19r2"]=res[-1][0]; out["d19"]=res[-1][0]-v19
    return out
def fmt(o):
    s = "19 %.3f 16 %.3f 52 %.3f | res %+.3f %+.3f %+.3f max %.3f R %.3f" % (o["v19"],o["v16"],o["v52"],*o["res"],o["max"],o["R"])
    if "d19" in o: s += " | r2 %.3f d %+.3f" % (o["v19r2"],o["d19"])
    if "diff3" in o: s += " | diff%% 3e6 %.2f 4e6 %.2f" % (o["diff3"],o["diff4"])
    if not o["conv"]: s += " NONCONV"
    return s
def variant(base, changes, path):
    p = json.load(open(base))
    for k,v in changes.items():
        a,b = k.split(".")
        p[a][b]=v
    json.dump(p, open(path,"w"), indent=2)
    return path
if __name__=="__main__":
    print(fmt(probe(sys.argv[1], "--r2" in sys.argv, "--diff" in sys.argv)))
