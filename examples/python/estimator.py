#!/usr/bin/env python3
"""An EKF in numpy in place of bikeloop's built-in estimator.

    bikeloop run --node estimator='.venv/bin/python examples/python/estimator.py'

or, started by hand (for a debugger):

    bikeloop run --external estimator           # prints the command line; then:
    .venv/bin/python examples/python/estimator.py --run-id ID --scenario RUN/scenario.toml

State (x, y, heading) of the robot; inputs the wheel odometry (v, omega); measurements the
range and bearing of known landmarks (Thrun, Burgard & Fox, Probabilistic Robotics, 2005,
sec. 7.4). The noise, P0, the landmark map and the lidar offset are the scenario's own.

Predict, Euler unicycle over dt:
    x' = x + v dt cos(th),  y' = y + v dt sin(th),  th' = th + omega dt
    G = df/dx,  V = df/du,  P' = G P G^T + V diag(v_var, om_var) V^T
Correct, per observation of landmark (lx, ly) seen from the lidar d ahead of (x, y):
    (dx, dy) = (lx - x - d cos th, ly - y - d sin th),  q = dx^2 + dy^2
    h = (sqrt(q), atan2(dy, dx) - th)  (the bearing wrapped to (-pi, pi])
    H = dh/dx (below), S = H P H^T + R, K = P H^T S^-1, gate: nu^T S^-1 nu <= 9.21 (99 %)
    x += K nu,  P = (I - K H) P (I - K H)^T + K R K^T  (Joseph form)
"""

import argparse
import sys
import math
import tomllib

import numpy as np

import bikeloop

GATE_99 = 9.2103  # chi-square(2) 99 % quantile


def per_landmark(value, n):
    return list(value) if isinstance(value, list) else [value] * n


class Ekf:
    def __init__(self, scenario):
        est, sim, start = scenario["estimator"], scenario["sim"], scenario["mission"]["start"]
        self.x = np.array([start["x"], start["y"], math.radians(start["heading_deg"])])
        self.P = np.diag(est["initial_covariance"])
        self.M = np.diag([est["v_var"], est["om_var"]])
        self.d = est["lidar_offset_m"]
        landmarks = sim["landmarks"]
        n = len(landmarks)
        self.landmarks = [np.array([l["x"], l["y"]]) for l in landmarks]
        self.R = [np.diag([r, b]) for r, b in zip(per_landmark(est["r_var"], n),
                                                  per_landmark(est["b_var"], n))]
        self.last_t = None
        self.updates = self.gated = 0
        self.nis_sum = 0.0

    def predict(self, v, omega, dt):
        th = self.x[2]
        G = np.array([[1, 0, -v * dt * math.sin(th)], [0, 1, v * dt * math.cos(th)], [0, 0, 1]])
        V = np.array([[dt * math.cos(th), 0], [dt * math.sin(th), 0], [0, dt]])
        self.x = self.x + np.array([v * dt * math.cos(th), v * dt * math.sin(th), omega * dt])
        self.x[2] = bikeloop.wrap_angle(self.x[2])
        self.P = G @ self.P @ G.T + V @ self.M @ V.T

    def correct(self, landmark_id, range_m, bearing_rad):
        x, y, th = self.x
        lx, ly = self.landmarks[landmark_id - 1]
        dx, dy = lx - x - self.d * math.cos(th), ly - y - self.d * math.sin(th)
        q = dx * dx + dy * dy
        r = math.sqrt(q)
        # d(dx)/dth = d sin th, d(dy)/dth = -d cos th
        ddx, ddy = self.d * math.sin(th), -self.d * math.cos(th)
        H = np.array([[-dx / r, -dy / r, (dx * ddx + dy * ddy) / r],
                      [dy / q, -dx / q, (dx * ddy - dy * ddx) / q - 1]])
        nu = np.array([range_m - r, bikeloop.wrap_angle(bearing_rad - (math.atan2(dy, dx) - th))])
        R = self.R[landmark_id - 1]
        S = H @ self.P @ H.T + R
        nis = float(nu @ np.linalg.solve(S, nu))
        if nis > GATE_99:
            self.gated += 1
            return
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ nu
        self.x[2] = bikeloop.wrap_angle(self.x[2])
        A = np.eye(3) - K @ H
        self.P = A @ self.P @ A.T + K @ R @ K.T
        self.updates += 1
        self.nis_sum += nis

    def on_tick(self, odometry, scan):
        t = odometry.stamp.sim_time_s
        if self.last_t is not None:
            # The odometry at tick k is the motion of the period that just ended.
            self.predict(odometry.v_mps, odometry.omega_radps, t - self.last_t)
        self.last_t = t
        for o in scan.valid() if scan else []:
            if 1 <= o.landmark_id <= len(self.landmarks):
                self.correct(o.landmark_id, o.range_m, o.bearing_rad)
        P = (self.P + self.P.T) / 2
        return bikeloop.estimate(*self.x, P.flatten(), updates=self.updates, gated=self.gated,
                                 nis_sum=self.nis_sum, nis_count=self.updates)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-id", help="the run to join (default: $BIKELOOP_RUN_ID, set "
                        "when the launcher starts this program)")
    parser.add_argument("--scenario", help="the run's scenario.toml (default: "
                        "$BIKELOOP_SCENARIO)")
    parser.add_argument("--report", help="where the launcher reads this node's counters")
    args, _ = parser.parse_known_args()  # the rest of the printed `bikeloop node` line
    try:
        if args.run_id:
            node = bikeloop.Node(args.run_id, "estimator", report=args.report,
                                 scenario=args.scenario)
        else:
            node = bikeloop.Node.from_env("estimator")
        scenario = args.scenario or bikeloop.node.env("BIKELOOP_SCENARIO")
        if scenario is None:
            sys.exit("estimator: give --scenario (the run's scenario.toml)")
        with open(scenario, "rb") as f:
            ekf = Ekf(tomllib.load(f))
        reason = node.run(ekf.on_tick)
    except bikeloop.BikeloopError as e:
        sys.exit(f"estimator: {e}")
    print(f"estimator: stopped ({reason}); {ekf.updates} updates, {ekf.gated} gated")


if __name__ == "__main__":
    main()
