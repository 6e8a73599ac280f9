import csv,sys
for d in sys.argv[1:]:
    rows=list(csv.DictReader(open(f'{d}/timeseries.csv')))
    v0=float(rows[0]['volume']); a0=float(rows[0]['area'])
    out=[]
    for kt in [5,10,20,30,40,50,60]:
        r=min(rows,key=lambda r:abs(float(r['kt'])-kt))
        out.append(f"kt {float(r['kt']):.0f}: D {float(r['D_xy']):.4f} dV {float(r['volume'])/v0-1:+.1e} dA {float(r['area'])/a0-1:+.4f}")
    print(d, '; '.join(out))
