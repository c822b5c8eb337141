// The radius of the centre of gravity's path on full lock at a held speed, under spec section 2's model
// and under the option kinematic_low_speed (docs/RESULTS.md, the drive ablation's "How it gets round"). From
// the checkout, after a release build:
//   g++ -std=c++20 -O2 -ffp-contract=off -I. docs/results/drive-no-hb-utd05/lock_circle.cpp \
//       build/envs/libhsac_envs.a -lcrypto -o /tmp/lock_circle && /tmp/lock_circle
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "envs/drive.h"

using namespace hsac::envs;

int main() {
    DriveCarParams spec, kin;
    kin.kinematic_below = kin.u_eff_min;
    std::printf("held u (m/s) spec: yaw rate (rad/s)  radius (m)   kinematic_low_speed: yaw rate  radius\n");
    for (double v : {0.3, 0.45, 0.6, 1.0, 1.5, 2.0, 2.5, 2.9, 3.0, 5.0}) {
        double yaw[2], radius[2];
        for (int m = 0; m < 2; m++) {
            DriveCar c{0, 0, 0, v, 0, 0, 0, 0};
            // a speed hold on the throttle for 30 s, the steering at full lock
            for (int k = 0; k < 20 * 30; k++)
                drive_car_step(c, m ? kin : spec, std::clamp(2.0 * (v - c.u), -1.0, 1.0), 1, false);
            yaw[m] = c.r;
            radius[m] = std::hypot(c.u, c.v) / c.r;
        }
        std::printf("%11.2f  %22.3f  %10.2f   %28.3f  %6.2f\n", v, yaw[0], radius[0], yaw[1], radius[1]);
    }
}
