# hand-brake steps of a suite trace (hsac eval --policy P --paths test --trace T.json) on the last 40 m of
# each path, the nearest centre-line point of each driven point found in a moving window; usage: finish_hb.py T.json
import json, math, sys
d=json.load(open(sys.argv[1]))
cnt=0; hb=0
for it in d['items']:
    c=it['course']; cx=c['x']; cy=c['y']
    L=[0.0]
    for i in range(1,len(cx)): L.append(L[-1]+math.hypot(cx[i]-cx[i-1],cy[i]-cy[i-1]))
    total=L[-1]; j=0
    for x,y,f in zip(it['x'],it['y'],it['flag']):
        best=None
        for i in range(max(0,j-20), min(len(cx), j+80)):
            dd=(cx[i]-x)**2+(cy[i]-y)**2
            if best is None or dd<best[0]: best=(dd,i)
        j=best[1]
        if f:
            hb+=1
            if total-L[j] < 40: cnt+=1
print('hb steps', hb, 'in the last 40 m', cnt)
