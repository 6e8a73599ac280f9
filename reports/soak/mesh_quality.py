import re, base64, struct, glob, sys, math
def arrays(path):
    s = open(path).read(); out = {}
    for m in re.finditer(r'<DataArray([^>]*)>\s*([A-Za-z0-9+/=\s]*?)\s*</DataArray>', s):
        attrs, data = m.group(1), m.group(2)
        name = re.search(r'Name="([^"]*)"', attrs); typ = re.search(r'type="([^"]*)"', attrs).group(1)
        raw = base64.b64decode(''.join(data.split()))
        n = struct.unpack('<Q', raw[:8])[0]; body = raw[8:8+n]
        fmt = {'Float64': 'd', 'Int64': 'q'}[typ]
        out[name.group(1) if name else 'Points'] = struct.unpack('<%d%s' % (n // 8, fmt), body)
    return out
sub=lambda a,b:(a[0]-b[0],a[1]-b[1],a[2]-b[2])
cross=lambda a,b:(a[1]*b[2]-a[2]*b[1],a[2]*b[0]-a[0]*b[2],a[0]*b[1]-a[1]*b[0])
dot=lambda a,b:a[0]*b[0]+a[1]*b[1]+a[2]*b[2]
norm=lambda a:math.sqrt(dot(a,a))
ref=None
for f in sorted(glob.glob(sys.argv[1] if len(sys.argv) > 1 else "." + '/capsule_*.vtp')):
    a = arrays(f); P = a['Points']; pts = [P[3*i:3*i+3] for i in range(len(P)//3)]
    C = a['connectivity']; tris = [C[3*i:3*i+3] for i in range(len(C)//3)]
    c = [sum(p[k] for p in pts)/len(pts) for k in range(3)]
    areas=[]; asp=[]; inward=0
    for t in tris:
        p0,p1,p2=(pts[i] for i in t)
        n=cross(sub(p1,p0),sub(p2,p0)); areas.append(0.5*norm(n))
        g=[(p0[k]+p1[k]+p2[k])/3-c[k] for k in range(3)]
        if dot(n,g)<0: inward+=1
        e=[norm(sub(p1,p0)),norm(sub(p2,p1)),norm(sub(p0,p2))]; asp.append(max(e)/min(e))
    if ref is None: ref=areas
    r=[x/y for x,y in zip(areas,ref)]
    step=int(re.search(r'_(\d+)\.vtp', f).group(1)); s=sorted(asp)
    print(f'kt {step/3000:6.1f}: area/area(kt 5) min {min(r):.3f} max {max(r):.3f}; edge ratio max {max(asp):.2f} p99 {s[int(.99*len(s))]:.2f}; inward {inward}; tri 392 area ratio {r[392]:.3f} edge ratio {asp[392]:.2f}')
