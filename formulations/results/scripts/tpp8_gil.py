import time, threading, numpy as np, highspy
def make():
    rng = np.random.default_rng(0)
    h = highspy.Highs(); h.setOptionValue("output_flag", False); h.setOptionValue("threads", 1)
    n, m = 3000, 1500
    h.addCols(n, rng.random(n), np.zeros(n), np.full(n, 10.0), 0, np.zeros(1, np.int32), np.zeros(0, np.int32), np.zeros(0))
    from scipy.sparse import random as sr
    A = sr(m, n, density=0.01, random_state=1, format="csr")
    h.addRows(m, np.ones(m), np.full(m, np.inf), A.nnz, A.indptr[:-1].astype(np.int32), A.indices.astype(np.int32), A.data)
    return h
hs = [make(), make()]
t = time.perf_counter(); [h.run() for h in hs]; s = time.perf_counter() - t
hs = [make(), make()]
t = time.perf_counter(); th = [threading.Thread(target=h.run) for h in hs]; [x.start() for x in th]; [x.join() for x in th]; p = time.perf_counter() - t
print(f"serial {s:.2f}s threads {p:.2f}s", hs[0].getInfo().simplex_iteration_count)
hs = [make(), make()]
t = time.perf_counter(); c = time.process_time(); th = [threading.Thread(target=h.run) for h in hs]; [x.start() for x in th]; [x.join() for x in th]
print(f"threads wall {time.perf_counter()-t:.2f} cpu {time.process_time()-c:.2f}")
