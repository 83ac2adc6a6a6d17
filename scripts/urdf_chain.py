#!/usr/bin/env python3
"""Writes a URDF chain of N links (revolute joints about z, 1 mm apart) or a star of N fixed
links to stdout: the size inputs of issue 15 (docs/fuzzing.md).

    scripts/urdf_chain.py 100000 > /tmp/chain.urdf        # chain
    scripts/urdf_chain.py --star 100000 > /tmp/star.urdf  # star of fixed links
"""
import sys


def main():
    args = sys.argv[1:]
    star = "--star" in args
    n = int([a for a in args if a != "--star"][0])
    out = sys.stdout
    out.write('<robot name="%s">\n' % ("star" if star else "chain"))
    for i in range(n):
        out.write('<link name="l%d"/>\n' % i)
    for i in range(1, n):
        parent = 0 if star else i - 1
        if star:
            out.write('<joint name="j%d" type="fixed"><parent link="l%d"/><child link="l%d"/>'
                      '<origin xyz="0 0 0.001"/></joint>\n' % (i, parent, i))
        else:
            out.write('<joint name="j%d" type="revolute"><parent link="l%d"/><child link="l%d"/>'
                      '<origin xyz="0 0 0.001"/><axis xyz="0 0 1"/>'
                      '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n' % (i, parent, i))
    out.write("</robot>\n")


if __name__ == "__main__":
    main()
