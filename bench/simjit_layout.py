"""STUDY (issue 13): the column layout of bench/simjit_kernel.py's packed arrays (no numba here,
so a loop using the ahead-of-time build imports without it)."""

# --- X: the per-run state and the step's outputs (n, X_WIDTH)
X_P, X_V, X_R, X_W, X_RPM = 0, 3, 6, 15, 18
X_RINT, X_PERR, X_DFILT, X_EP, X_EV = 24, 27, 30, 33, 36
X_AD, X_AQ, X_ADUCT, X_ROTR, X_FRAC, X_UDUCT = 39, 42, 45, 46, 55, 56
X_RHAT, X_CMD, X_THRUST, X_FB, X_ACC, X_GYRO = 57, 66, 72, 73, 76, 79
X_Z = 82  # the Vicon measurement of the step (run_chunk, at mocap steps)
X_WIDTH = 85
# --- U: the per-run inputs held between their updates (n, U_WIDTH)
U_GAIN, U_GF, U_GT, U_ERR, U_ANOISE, U_GBIAS, U_GNOISE = 0, 6, 9, 12, 21, 24, 27  # 30 unused
U_MXI = 31  # the Vicon noise draw (run_chunk, read at mocap steps)
U_WIDTH = 34
# --- C: constants (C_WIDTH,)
C_KP, C_KV, C_LIM, C_G, C_TANT, C_PUSH, C_PULL, C_MASS, C_TLO, C_THI = (
    0, 2, 4, 5, 6, 7, 8, 9, 10, 11)
C_NKR, C_RLIM, C_ILIM, C_DT, C_DALPHA, C_J, C_RKP, C_RKI, C_RKD, C_SCALE = (
    12, 15, 18, 19, 20, 21, 24, 27, 30, 33)
C_RK, C_IDLE, C_RMAX, C_DMAX, C_DEAD, C_ALPHA, C_DPUSHK, C_DPULLK, C_DH, C_CD, C_GYRO = (
    36, 37, 38, 39, 40, 41, 47, 48, 49, 50, 51)
C_EKP, C_EKV, C_MSTD = 54, 55, 56  # estimator gains x mocap dt; Vicon position noise std
C_WIDTH = 57
