#include "navsafe/evaluator/ros2_schemas.h"

#include <functional>
#include <map>
#include <set>
#include <sstream>

namespace navsafe {
namespace ros2 {
namespace {

// pkg/msg/Name -> its .msg definition (fields and constants, wire order).
// The field types are what idl/ros2/ros2_msgs.idl maps to IDL: keep the two
// in step.
const std::map<std::string, std::string>& Definitions() {
  static const std::map<std::string, std::string> defs = {
      {"builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"},
      {"builtin_interfaces/msg/Duration", "int32 sec\nuint32 nanosec\n"},
      {"std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
      {"std_msgs/msg/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"},
      {"geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
      {"geometry_msgs/msg/Pose", "Point position\nQuaternion orientation\n"},
      {"geometry_msgs/msg/PoseWithCovariance", "Pose pose\nfloat64[36] covariance\n"},
      {"geometry_msgs/msg/Twist", "Vector3 linear\nVector3 angular\n"},
      {"geometry_msgs/msg/TwistWithCovariance", "Twist twist\nfloat64[36] covariance\n"},
      {"geometry_msgs/msg/Transform", "Vector3 translation\nQuaternion rotation\n"},
      {"geometry_msgs/msg/TransformStamped",
       "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"},
      {"sensor_msgs/msg/LaserScan",
       "std_msgs/Header header\n"
       "float32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n"
       "float32 time_increment\nfloat32 scan_time\n"
       "float32 range_min\nfloat32 range_max\n"
       "float32[] ranges\nfloat32[] intensities\n"},
      {"sensor_msgs/msg/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"},
      {"nav_msgs/msg/Odometry",
       "std_msgs/Header header\nstring child_frame_id\n"
       "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n"},
      {"tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"},
      {"visualization_msgs/msg/UVCoordinate", "float32 u\nfloat32 v\n"},
      {"visualization_msgs/msg/MeshFile", "string filename\nuint8[] data\n"},
      {"visualization_msgs/msg/Marker",
       "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\n"
       "int32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\n"
       "int32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\n"
       "int32 TRIANGLE_LIST=11\n"
       "int32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n"
       "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n"
       "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n"
       "builtin_interfaces/Duration lifetime\nbool frame_locked\n"
       "geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\n"
       "string texture_resource\nsensor_msgs/CompressedImage texture\n"
       "UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n"
       "MeshFile mesh_file\nbool mesh_use_embedded_materials\n"},
      {"visualization_msgs/msg/MarkerArray", "Marker[] markers\n"},
  };
  return defs;
}

bool IsPrimitive(const std::string& t) {
  static const std::set<std::string> prims = {"bool",   "byte",  "char",   "float32", "float64",
                                              "int8",   "uint8", "int16",  "uint16",  "int32",
                                              "uint32", "int64", "uint64", "string",  "wstring"};
  return prims.count(t) > 0;
}

// The message types a definition uses, in field order, as pkg/msg/Name.
std::vector<std::string> Uses(const std::string& type, const std::string& def) {
  const std::string pkg = type.substr(0, type.find('/'));
  std::vector<std::string> out;
  std::istringstream in(def);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string t;
    if (!(ls >> t) || t[0] == '#' || line.find('=') != std::string::npos) continue;
    t = t.substr(0, t.find('['));  // T[], T[N], T[<=N]
    t = t.substr(0, t.find('<'));  // string<=N
    if (IsPrimitive(t)) continue;
    const size_t slash = t.find('/');
    out.push_back(slash == std::string::npos ? pkg + "/msg/" + t
                                             : t.substr(0, slash) + "/msg/" + t.substr(slash + 1));
  }
  return out;
}

}  // namespace

Status Ros2MsgSchema(const std::string& type, std::string* text) {
  const auto& defs = Definitions();
  if (!defs.count(type)) return Status::NotFound("no ROS 2 definition of " + type);
  text->clear();
  std::set<std::string> seen{type};
  std::vector<std::string> order;  // dependencies, depth first, once each
  std::function<Status(const std::string&)> visit = [&](const std::string& t) -> Status {
    for (const auto& u : Uses(t, defs.at(t))) {
      if (!defs.count(u)) return Status::Internal(t + " uses " + u + ", which has no definition");
      if (!seen.insert(u).second) continue;
      order.push_back(u);
      NAVSAFE_RETURN_IF_ERROR(visit(u));
    }
    return Status::Ok();
  };
  NAVSAFE_RETURN_IF_ERROR(visit(type));
  *text = defs.at(type);
  for (const auto& u : order) {
    *text += std::string(80, '=') + "\nMSG: " + u + "\n" + defs.at(u);
  }
  return Status::Ok();
}

std::vector<std::string> KnownRos2Types() {
  std::vector<std::string> out;
  for (const auto& [k, v] : Definitions()) out.push_back(k);
  return out;
}

}  // namespace ros2
}  // namespace navsafe
