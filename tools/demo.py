"""`make demo`: a short look at what the core does (placeholder until the demo on demo/ data lands).

Takes a few rotations an animator meets, converts each to all six Euler orders with rotmath, and shows
how far each order is from gimbal lock: the order to pick is the one with the largest margin.
"""

import numpy as np

from rotation_doctor import rotmath

ALERT_DEGREES = 10.0


def quaternion_about(axis, degrees):
    """Unit quaternion (w, x, y, z) of a turn by ``degrees`` about ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    half = np.radians(degrees) / 2.0
    return np.concatenate([[np.cos(half)], np.sin(half) * axis / np.linalg.norm(axis)])


def show(title, q):
    q = np.asarray(q, dtype=np.float64)
    print(f"\n{title}\n  quaternion (w, x, y, z) = ({', '.join(f'{v:+.4f}' for v in q)})")
    print("  order        X        Y        Z    gimbal margin")
    margins = {}
    for order in rotmath.EULER_ORDERS:
        x, y, z = np.degrees(rotmath.from_quaternion(q, order))
        margin = float(rotmath.gimbal_margin_of_quaternion(q, order))
        margins[order] = margin
        flag = "  <- near gimbal lock" if margin < ALERT_DEGREES else ""
        print(f"  {order}   {x:8.2f} {y:8.2f} {z:8.2f}   {margin:8.2f} deg{flag}")
    best = max(margins, key=margins.get)
    print(f"  safest order here: {best} ({margins[best]:.1f} degrees from lock)")


def main():
    print("Rotation Doctor demo: one rotation, six Euler orders, and how close each is to gimbal lock.")
    show("A bone pitched 88 degrees up about Y (a shoulder raised overhead):",
         quaternion_about((0, 1, 0), 88.0))
    show("30 degrees about X, then 45 about Z (XYZ Euler (30, 0, 45)):",
         rotmath.to_quaternion(np.radians([30.0, 0.0, 45.0]), "XYZ"))
    q = quaternion_about((1, 1, 0), 120.0)
    show("120 degrees about the diagonal (1, 1, 0), stored with the opposite sign (-q is the same pose):", -q)


if __name__ == "__main__":
    main()
