// A peer for bench/peer_cgal.py: CGAL's Efficient RANSAC (Schnabel et al. 2007) on one cloud.
//
//   cgal_efficient_ransac IN.bin OUT.bin epsilon cluster_epsilon min_points normal_threshold
//
// IN.bin: float32 rows x y z nx ny nz (normals estimated by the caller). OUT.bin: int32 shape
// index per input point (-1: none). Prints one line of JSON: shapes found per type and the
// detection wall time (reading and writing excluded). Planes, cylinders and spheres only, the
// shapes afford extracts. Built by bench/peer_cgal.py with Debian's libcgal-dev.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Shape_detection/Efficient_RANSAC.h>
#include <CGAL/property_map.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <utility>
#include <vector>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using PointWithNormal = std::pair<Point, Vector>;
using Cloud = std::vector<PointWithNormal>;
using PointMap = CGAL::First_of_pair_property_map<PointWithNormal>;
using NormalMap = CGAL::Second_of_pair_property_map<PointWithNormal>;
using Traits = CGAL::Shape_detection::Efficient_RANSAC_traits<Kernel, Cloud, PointMap, NormalMap>;
using Ransac = CGAL::Shape_detection::Efficient_RANSAC<Traits>;
using PlaneShape = CGAL::Shape_detection::Plane<Traits>;
using CylinderShape = CGAL::Shape_detection::Cylinder<Traits>;
using SphereShape = CGAL::Shape_detection::Sphere<Traits>;

int main(int argc, char** argv) {
    if (argc != 7) {
        std::cerr << "usage: " << argv[0]
                  << " IN.bin OUT.bin epsilon cluster_epsilon min_points normal_threshold\n";
        return 2;
    }
    std::ifstream in(argv[1], std::ios::binary | std::ios::ate);
    if (!in) { std::cerr << argv[1] << ": cannot read\n"; return 2; }
    const std::streamsize bytes = in.tellg();
    in.seekg(0);
    std::vector<float> raw(static_cast<size_t>(bytes) / sizeof(float));
    in.read(reinterpret_cast<char*>(raw.data()), bytes);
    const size_t n = raw.size() / 6;
    Cloud cloud;
    cloud.reserve(n);
    for (size_t i = 0; i < n; ++i) {
        const float* r = &raw[6 * i];
        cloud.emplace_back(Point(r[0], r[1], r[2]), Vector(r[3], r[4], r[5]));
    }

    Ransac ransac;
    Ransac::Parameters parameters;
    parameters.epsilon = std::atof(argv[3]);
    parameters.cluster_epsilon = std::atof(argv[4]);
    parameters.min_points = static_cast<std::size_t>(std::atol(argv[5]));
    parameters.normal_threshold = std::atof(argv[6]);
    parameters.probability = 0.05;

    const auto start = std::chrono::steady_clock::now();
    ransac.set_input(cloud);
    ransac.add_shape_factory<PlaneShape>();
    ransac.add_shape_factory<CylinderShape>();
    ransac.add_shape_factory<SphereShape>();
    ransac.detect(parameters);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    std::vector<int> label(n, -1);
    int index = 0, planes = 0, cylinders = 0, spheres = 0;
    for (const auto& shape : ransac.shapes()) {
        if (dynamic_cast<PlaneShape*>(shape.get())) ++planes;
        else if (dynamic_cast<CylinderShape*>(shape.get())) ++cylinders;
        else if (dynamic_cast<SphereShape*>(shape.get())) ++spheres;
        for (std::size_t i : shape->indices_of_assigned_points()) label[i] = index;
        ++index;
    }
    std::ofstream out(argv[2], std::ios::binary);
    out.write(reinterpret_cast<const char*>(label.data()), static_cast<std::streamsize>(n * sizeof(int)));
    std::printf("{\"points\": %zu, \"planes\": %d, \"cylinders\": %d, \"spheres\": %d, \"detect_s\": %.4f}\n",
                n, planes, cylinders, spheres, seconds);
    return 0;
}
