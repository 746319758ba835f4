#!/usr/bin/env python3
"""Writes a large CityGML 2.0 file of LoD2 box buildings (a roof and four walls each, 20 m apart
at UTM-like coordinates) for the city model reader's size and memory figures in
docs/reliability.md.

    eval/make_citygml.py OUT.gml MEGABYTES
"""
import sys


def ring(points):
    points = points + [points[0]]
    coords = " ".join("%.3f %.3f %.3f" % p for p in points)
    return ('<gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing>'
            '<gml:posList srsDimension="3">' + coords + '</gml:posList></gml:LinearRing>'
            '</gml:exterior></gml:Polygon></gml:surfaceMember>\n')


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    target = int(sys.argv[2]) * 1000000
    with open(sys.argv[1], "w") as out:
        out.write('<?xml version="1.0" encoding="UTF-8"?>\n'
                  '<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0" '
                  'xmlns:bldg="http://www.opengis.net/citygml/building/2.0" '
                  'xmlns:gml="http://www.opengis.net/gml">\n')
        i = size = 0
        while size < target:
            x, y, h = 500000 + (i % 1000) * 20.0, 5400000 + (i // 1000) * 20.0, 10 + i % 7
            ground = [(x, y, 100), (x + 10, y, 100), (x + 10, y + 10, 100), (x, y + 10, 100)]
            roof = [(a, b, 100 + h) for a, b, _ in ground]
            s = ('<core:cityObjectMember><bldg:Building gml:id="B%d"><bldg:lod2MultiSurface>'
                 '<gml:MultiSurface>\n' % i)
            s += ring(roof)
            for k in range(4):
                s += ring([ground[k], ground[(k + 1) % 4], roof[(k + 1) % 4], roof[k]])
            s += '</gml:MultiSurface></bldg:lod2MultiSurface></bldg:Building></core:cityObjectMember>\n'
            out.write(s)
            size += len(s)
            i += 1
        out.write('</core:CityModel>\n')
    print(i, "buildings")


if __name__ == "__main__":
    main()
