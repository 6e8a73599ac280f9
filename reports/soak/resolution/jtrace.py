# Run from the folder that holds the runs (ref, ref2, a4, ...): python3 jtrace.py a4 a4l2 ...
# Per-element area ratio J = A/A_ref against the undeformed icosphere (the a = 4 run's frame at
# step 1, scaled by a^2), longest/shortest edge, inward-facing triangles, per VTK frame of a run.
import re, glob, sys, math, csv, os
sys.path.insert(0, os.path.dirname(__file__))
exec(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'mesh_quality.py')).read().split('sub=lambda')[0])
sub=lambda a,b:(a[0]-b[0],a[1]-b[1],a[2]-b[2])
cross=lambda a,b:(a[1]*b[2]-a[2]*b[1],a[2]*b[0]-a[0]*b[2],a[0]*b[1]-a[1]*b[0])
dot=lambda a,b:a[0]*b[0]+a[1]*b[1]+a[2]*b[2]
norm=lambda a:math.sqrt(dot(a,a))
def frame(f):
    a=arrays(f); P=a['Points']; pts=[P[3*i:3*i+3] for i in range(len(P)//3)]
    C=a['connectivity']; tris=[C[3*i:3*i+3] for i in range(len(C)//3)]
    return pts,tris
def tri_stats(pts,tris):
    c=[sum(p[k] for p in pts)/len(pts) for k in range(3)]
    areas=[];asp=[];inward=0
    for t in tris:
        p0,p1,p2=(pts[i] for i in t); n=cross(sub(p1,p0),sub(p2,p0)); areas.append(0.5*norm(n))
        g=[(p0[k]+p1[k]+p2[k])/3-c[k] for k in range(3)]
        if dot(n,g)<0: inward+=1
        e=[norm(sub(p1,p0)),norm(sub(p2,p1)),norm(sub(p0,p2))]; asp.append(max(e)/min(e))
    return areas,asp,inward
REF={}
for lv in ['ref','ref2']:
    p_,t_=frame(glob.glob('./'+lv+'/capsule_*.vtp')[0]); a_,_,_=tri_stats(p_,t_); REF[len(t_)]=[x/16.0 for x in a_]
for d in sys.argv[1:]:
    a=float(re.search(r'radius = ([0-9.]+)',open(d+'/scene.toml').read()).group(1))
    kt={}
    for row in csv.DictReader(open(d+'/timeseries.csv')): kt[int(row['step'])]=float(row['kt'])
    print(f'# {d}: a = {a}')
    for f in sorted(glob.glob(d+'/capsule_*.vtp')):
        ra=REF[len(frame(f)[1])]
        step=int(re.search(r'_(\d+)\.vtp',f).group(1)); pts,tris=frame(f); ar,asp,inw=tri_stats(pts,tris)
        J=sorted(x/(r*a*a) for x,r in zip(ar,ra)); s=sorted(asp)
        t=min(kt, key=lambda k: abs(k-step)); 
        print(f'kt {kt[t]:6.1f}: J min {J[0]:.3f} p1 {J[len(J)//100]:.3f} p99 {J[99*len(J)//100]:.3f} max {J[-1]:.3f}; sum J/N {sum(J)/len(J):.4f}; edge ratio max {s[-1]:.2f} p99 {s[99*len(s)//100]:.2f}; inward {inw}')
