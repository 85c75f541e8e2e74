// dpp_ros2_peer: an independent ROS 2 peer on eProsima Fast DDS (the library ROS 2's default
// middleware, rmw_fastrtps, wraps) for testing dplusplus's DDS node. It publishes what the
// rest of a ROS 2 system would (/map, /goal_pose, /initialpose, /tf, /cmd_vel, /plan), with
// ROS 2's topic names (rt/...), type names (pkg::msg::dds_::Name_) and QoS, subscribes the
// topics given to --expect and prints one JSON line per message and a JSON summary.
// Every participant is confined to loopback: UDPv4 on 127.0.0.1 only, no multicast, unicast
// discovery to 127.0.0.1. Options: tests/ros2_peer/README.md.

#include "ros2_msgsPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps::rtps;
namespace bi = builtin_interfaces::msg::dds_;
namespace gm = geometry_msgs::msg::dds_;
namespace nm = nav_msgs::msg::dds_;
namespace sm = std_msgs::msg::dds_;

namespace {

using Clock = std::chrono::steady_clock;

// Bad input: one line on stderr and exit 2 (the project's convention for user errors).
struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

std::mutex out_mutex;
std::atomic<bool> stop_requested{false};
Clock::time_point start_time;

// Set once the summary is out: the readers' threads still take messages until the
// participant goes, but the summary stays the last line.
bool summarised = false;

void emit(const std::string& line, bool summary = false) {
    std::lock_guard<std::mutex> lock(out_mutex);
    if (summarised) return;
    summarised = summary;
    std::fputs(line.c_str(), stdout);
    std::fputc('\n', stdout);
    std::fflush(stdout);
}

bool verbose = false;

double elapsed() { return std::chrono::duration<double>(Clock::now() - start_time).count(); }

void log(const std::string& line) {
    if (verbose) {
        std::lock_guard<std::mutex> lock(out_mutex);
        std::fprintf(stderr, "dpp_ros2_peer: %s (%.3f s)\n", line.c_str(), elapsed());
    }
}

// ---- JSON ----------------------------------------------------------------------------------

std::string jstr(const std::string& s) {
    std::string out = "\"";
    for (unsigned char c : s) {
        if (c == '"' || c == '\\') {
            out += '\\';
            out += static_cast<char>(c);
        } else if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
        } else {
            out += static_cast<char>(c);
        }
    }
    return out + "\"";
}

std::string jnum(double v) {
    if (!std::isfinite(v)) return "null";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

std::string jarr(const std::vector<double>& v) {
    std::string out = "[";
    for (size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + jnum(v[i]);
    return out + "]";
}

// A JSON object built field by field, in order.
struct Obj {
    std::string body;
    Obj& raw(const std::string& key, const std::string& value) {
        body += (body.empty() ? "" : ",") + jstr(key) + ":" + value;
        return *this;
    }
    Obj& str(const std::string& key, const std::string& v) { return raw(key, jstr(v)); }
    Obj& num(const std::string& key, double v) { return raw(key, jnum(v)); }
    Obj& integer(const std::string& key, long long v) { return raw(key, std::to_string(v)); }
    Obj& arr(const std::string& key, const std::vector<double>& v) { return raw(key, jarr(v)); }
    std::string text() const { return "{" + body + "}"; }
};

// ---- geometry, CRC -------------------------------------------------------------------------

double yaw_of(const gm::Quaternion_& q) {
    return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()), 1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

gm::Quaternion_ quaternion(double yaw) {
    gm::Quaternion_ q;
    q.z(std::sin(yaw / 2.0));
    q.w(std::cos(yaw / 2.0));
    return q;
}

std::vector<double> xyyaw(const gm::Pose_& p) { return {p.position().x(), p.position().y(), yaw_of(p.orientation())}; }

uint32_t crc32(const uint8_t* data, size_t n) {  // zlib's CRC-32 (Python's zlib.crc32)
    static uint32_t table[256];
    static bool ready = false;
    if (!ready) {
        for (uint32_t i = 0; i < 256; ++i) {
            uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            table[i] = c;
        }
        ready = true;
    }
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

// ---- options -------------------------------------------------------------------------------

std::vector<double> numbers(const std::string& option, const std::string& text, size_t min_n, size_t max_n) {
    std::vector<double> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        double v = std::strtod(item.c_str(), &end);
        if (item.empty() || *end != '\0' || !std::isfinite(v))
            throw InputError(option + ": '" + text + "' is not a list of numbers");
        out.push_back(v);
    }
    if (out.size() < min_n || out.size() > max_n)
        throw InputError(option + ": '" + text + "' needs " + std::to_string(min_n) +
                         (min_n == max_n ? "" : " to " + std::to_string(max_n)) + " comma-separated numbers");
    return out;
}

long long integer(const std::string& option, const std::string& text, long long lo, long long hi) {
    char* end = nullptr;
    long long v = std::strtoll(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || v < lo || v > hi)
        throw InputError(option + ": '" + text + "' is not an integer in " + std::to_string(lo) + ".." +
                         std::to_string(hi));
    return v;
}

struct Options {
    int domain = 0;
    std::optional<std::string> map_file;
    double resolution = 0.05;
    std::vector<double> origin{0.0, 0.0, 0.0};
    std::string frame = "map";
    std::string odom_frame = "odom";
    std::string base_frame = "base_link";
    double occupied_thresh = 0.65;
    double free_thresh = 0.196;
    long long map_late_ms = 0;
    std::optional<std::vector<double>> goal, initialpose, tf, twist;
    std::optional<std::vector<std::vector<double>>> path;
    bool twist_stamped = false;
    std::vector<std::string> expect;
    long long count = 1;
    double timeout = 30.0;
    double rate = 10.0;
    long long settle_ms = 500;
    long long repeat_ms = 0;
    std::optional<std::pair<int32_t, uint32_t>> stamp;
    std::optional<std::string> dump;
    std::map<std::string, std::string> remap;  // published topic -> the name it is sent on
};

const char* USAGE =
    "usage: dpp_ros2_peer --domain D [--map FILE.pgm --resolution R --origin X,Y[,YAW] --frame F]\n"
    "       [--map-late-ms N] [--goal X,Y[,YAW]] [--initialpose X,Y,YAW] [--tf X,Y,YAW]\n"
    "       [--twist VX,WZ|VX,VY,VZ,WX,WY,WZ [--twist-stamped]] [--path X,Y[,YAW];X,Y[,YAW]...]\n"
    "       [--expect TOPIC[:pkg/msg/Type],...] [--count N] [--timeout S] [--rate HZ]\n"
    "       [--settle-ms N] [--repeat-ms N] [--stamp SEC[.FRACTION]]\n"
    "       [--remap FROM:=TO ...] [--dump WHAT] [--verbose]\n"
    "WHAT: map goal initialpose tf twist path (prints the message's CDR bytes, hex, and exits)\n";

std::pair<int32_t, uint32_t> parse_stamp(const std::string& text) {
    auto dot = text.find('.');
    std::string whole = text.substr(0, dot);
    std::string frac = dot == std::string::npos ? "" : text.substr(dot + 1);
    if (frac.size() > 9 || frac.find_first_not_of("0123456789") != std::string::npos)
        throw InputError("--stamp: '" + text + "' is not SEC[.FRACTION] with at most 9 decimals");
    int32_t sec = static_cast<int32_t>(integer("--stamp", whole, 0, 2147483647LL));
    frac.resize(9, '0');
    return {sec, static_cast<uint32_t>(std::stoul(frac))};
}

Options parse(int argc, char** argv) {
    Options o;
    bool have_domain = false;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw InputError(a + " needs a value");
            return argv[++i];
        };
        if (a == "--domain") {
            o.domain = static_cast<int>(integer(a, value(), 0, 232));
            have_domain = true;
        } else if (a == "--map") {
            o.map_file = value();
        } else if (a == "--resolution") {
            o.resolution = numbers(a, value(), 1, 1)[0];
            if (o.resolution <= 0) throw InputError("--resolution must be positive");
        } else if (a == "--origin") {
            o.origin = numbers(a, value(), 2, 3);
            o.origin.resize(3, 0.0);
        } else if (a == "--frame") {
            o.frame = value();
        } else if (a == "--odom-frame") {
            o.odom_frame = value();
        } else if (a == "--base-frame") {
            o.base_frame = value();
        } else if (a == "--occupied-thresh") {
            o.occupied_thresh = numbers(a, value(), 1, 1)[0];
        } else if (a == "--free-thresh") {
            o.free_thresh = numbers(a, value(), 1, 1)[0];
        } else if (a == "--map-late-ms") {
            o.map_late_ms = integer(a, value(), 0, 3600000);
        } else if (a == "--goal") {
            o.goal = numbers(a, value(), 2, 3);
            o.goal->resize(3, 0.0);
        } else if (a == "--initialpose") {
            o.initialpose = numbers(a, value(), 3, 3);
        } else if (a == "--tf") {
            o.tf = numbers(a, value(), 3, 3);
        } else if (a == "--twist") {
            auto v = numbers(a, value(), 2, 6);
            if (v.size() == 2) v = {v[0], 0, 0, 0, 0, v[1]};
            if (v.size() != 6) throw InputError("--twist is VX,WZ or VX,VY,VZ,WX,WY,WZ");
            o.twist = v;
        } else if (a == "--twist-stamped") {
            o.twist_stamped = true;
        } else if (a == "--path") {
            std::vector<std::vector<double>> poses;
            std::stringstream ss(value());
            std::string item;
            while (std::getline(ss, item, ';')) {
                auto p = numbers("--path", item, 2, 3);
                p.resize(3, 0.0);
                poses.push_back(p);
            }
            o.path = poses;
        } else if (a == "--expect") {
            std::stringstream ss(value());
            std::string item;
            while (std::getline(ss, item, ','))
                if (!item.empty()) o.expect.push_back(item);
        } else if (a == "--count") {
            o.count = integer(a, value(), 1, 1000000000);
        } else if (a == "--timeout") {
            o.timeout = numbers(a, value(), 1, 1)[0];
            if (o.timeout <= 0) throw InputError("--timeout must be positive");
        } else if (a == "--rate") {
            o.rate = numbers(a, value(), 1, 1)[0];
            if (o.rate <= 0) throw InputError("--rate must be positive");
        } else if (a == "--settle-ms") {
            o.settle_ms = integer(a, value(), 0, 600000);
        } else if (a == "--repeat-ms") {
            o.repeat_ms = integer(a, value(), 0, 600000);
        } else if (a == "--stamp") {
            o.stamp = parse_stamp(value());
        } else if (a == "--dump") {
            o.dump = value();
        } else if (a == "--remap" || a == "-r") {
            std::string rule = value();
            auto sep = rule.find(":=");
            if (sep == std::string::npos || sep == 0 || sep + 2 == rule.size())
                throw InputError(a + ": '" + rule + "' is not FROM:=TO");
            o.remap[rule.substr(0, sep)] = rule.substr(sep + 2);
        } else if (a == "--verbose") {
            verbose = true;
        } else if (a == "--help" || a == "-h") {
            std::fputs(USAGE, stdout);
            std::exit(0);
        } else {
            throw InputError("unknown option " + a + " (--help lists them)");
        }
    }
    if (!have_domain && !o.dump) throw InputError("--domain D is required");
    return o;
}

// ---- messages ------------------------------------------------------------------------------

bi::Time_ stamp_now(const Options& o) {
    bi::Time_ t;
    if (o.stamp) {
        t.sec(o.stamp->first);
        t.nanosec(o.stamp->second);
    } else {
        auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
        t.sec(static_cast<int32_t>(ns / 1000000000LL));
        t.nanosec(static_cast<uint32_t>(ns % 1000000000LL));
    }
    return t;
}

sm::Header_ header(const Options& o, const std::string& frame) {
    sm::Header_ h;
    h.stamp(stamp_now(o));
    h.frame_id(frame);
    return h;
}

gm::Pose_ pose(double x, double y, double yaw) {
    gm::Pose_ p;
    p.position().x(x);
    p.position().y(y);
    p.orientation(quaternion(yaw));
    return p;
}

// A map_server PGM (P5 or P2, maxval <= 65535) read as nav2's map_io does in trinary mode:
// occupancy from the gray level, rows stored bottom-up.
nm::OccupancyGrid_ read_map(const Options& o) {
    std::ifstream in(*o.map_file, std::ios::binary);
    if (!in) throw InputError("--map: cannot read " + *o.map_file);
    auto token = [&]() {
        std::string t;
        int c;
        while ((c = in.get()) != EOF) {
            if (c == '#') {
                while ((c = in.get()) != EOF && c != '\n') {}
                continue;
            }
            if (std::isspace(c)) {
                if (!t.empty()) break;
                continue;
            }
            t += static_cast<char>(c);
        }
        return t;
    };
    std::string magic = token();
    if (magic != "P5" && magic != "P2") throw InputError("--map: " + *o.map_file + " is not a PGM (P5 or P2)");
    long long w = integer("--map width", token(), 1, 1 << 16);
    long long h = integer("--map height", token(), 1, 1 << 16);
    long long maxval = integer("--map maxval", token(), 1, 65535);
    std::vector<uint32_t> pixels(static_cast<size_t>(w * h));
    if (magic == "P5") {
        size_t bytes = maxval < 256 ? 1 : 2;
        std::vector<unsigned char> raw(pixels.size() * bytes);
        in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size()));
        if (static_cast<size_t>(in.gcount()) != raw.size()) throw InputError("--map: " + *o.map_file + " is cut short");
        for (size_t i = 0; i < pixels.size(); ++i)
            pixels[i] = bytes == 1 ? raw[i] : (static_cast<uint32_t>(raw[2 * i]) << 8 | raw[2 * i + 1]);
    } else {
        for (auto& p : pixels) p = static_cast<uint32_t>(integer("--map pixel", token(), 0, maxval));
    }
    nm::OccupancyGrid_ m;
    m.header(header(o, o.frame));
    m.info().map_load_time(m.header().stamp());
    m.info().resolution(static_cast<float>(o.resolution));
    m.info().width(static_cast<uint32_t>(w));
    m.info().height(static_cast<uint32_t>(h));
    m.info().origin(pose(o.origin[0], o.origin[1], o.origin[2]));
    auto& data = m.data();
    data.resize(pixels.size());
    for (long long r = 0; r < h; ++r) {
        for (long long c = 0; c < w; ++c) {
            uint32_t v = pixels[static_cast<size_t>(r * w + c)];
            // GraphicsMagick's 16-bit quantum, as nav2 reads it (docs: dplusplus.world.rosmap).
            double quantum = maxval == 255 ? 257.0 * v : std::round(v * 65535.0 / static_cast<double>(maxval));
            double occ = 1.0 - quantum / 65535.0;
            int8_t value = o.occupied_thresh < occ ? 100 : (occ < o.free_thresh ? 0 : -1);
            data[static_cast<size_t>((h - 1 - r) * w + c)] = static_cast<uint8_t>(value);
        }
    }
    return m;
}

gm::PoseStamped_ goal_msg(const Options& o) {
    gm::PoseStamped_ m;
    m.header(header(o, o.frame));
    m.pose(pose((*o.goal)[0], (*o.goal)[1], (*o.goal)[2]));
    return m;
}

gm::PoseWithCovarianceStamped_ initialpose_msg(const Options& o) {
    gm::PoseWithCovarianceStamped_ m;
    m.header(header(o, o.frame));
    m.pose().pose(pose((*o.initialpose)[0], (*o.initialpose)[1], (*o.initialpose)[2]));
    // RViz's "2D Pose Estimate" covariance: 0.25 m^2 in x and y, (pi/12)^2 in yaw.
    m.pose().covariance()[0] = 0.25;
    m.pose().covariance()[7] = 0.25;
    m.pose().covariance()[35] = std::pow(M_PI / 12.0, 2);
    return m;
}

tf2_msgs::msg::dds_::TFMessage_ tf_msg(const Options& o) {
    tf2_msgs::msg::dds_::TFMessage_ m;
    gm::TransformStamped_ map_odom;
    map_odom.header(header(o, o.frame));
    map_odom.child_frame_id(o.odom_frame);
    map_odom.transform().rotation().w(1.0);
    gm::TransformStamped_ odom_base;
    odom_base.header(header(o, o.odom_frame));
    odom_base.child_frame_id(o.base_frame);
    odom_base.transform().translation().x((*o.tf)[0]);
    odom_base.transform().translation().y((*o.tf)[1]);
    odom_base.transform().rotation(quaternion((*o.tf)[2]));
    m.transforms().push_back(map_odom);
    m.transforms().push_back(odom_base);
    return m;
}

gm::Twist_ twist_msg(const Options& o) {
    gm::Twist_ m;
    const auto& v = *o.twist;
    m.linear().x(v[0]);
    m.linear().y(v[1]);
    m.linear().z(v[2]);
    m.angular().x(v[3]);
    m.angular().y(v[4]);
    m.angular().z(v[5]);
    return m;
}

gm::TwistStamped_ twist_stamped_msg(const Options& o) {
    gm::TwistStamped_ m;
    m.header(header(o, o.base_frame));
    m.twist(twist_msg(o));
    return m;
}

nm::Path_ path_msg(const Options& o) {
    nm::Path_ m;
    m.header(header(o, o.frame));
    for (const auto& p : *o.path) {
        gm::PoseStamped_ ps;
        ps.header(m.header());
        ps.pose(pose(p[0], p[1], p[2]));
        m.poses().push_back(ps);
    }
    return m;
}

// ---- what a received message prints ------------------------------------------------------

Obj& stamp_fields(Obj& j, const sm::Header_& h) {
    return j.str("frame_id", h.frame_id()).integer("stamp_sec", h.stamp().sec()).integer("stamp_nanosec", h.stamp().nanosec());
}

void describe(Obj& j, const nm::OccupancyGrid_& m) {
    stamp_fields(j, m.header());
    const auto& d = m.data();
    long long occupied = 0, free_cells = 0, unknown = 0;
    for (uint8_t b : d) {
        int8_t v = static_cast<int8_t>(b);
        if (v < 0) ++unknown;
        else if (v == 0) ++free_cells;
        else ++occupied;
    }
    j.integer("width", m.info().width())
        .integer("height", m.info().height())
        .num("resolution", m.info().resolution())
        .arr("origin", xyyaw(m.info().origin()))
        .integer("cells", static_cast<long long>(d.size()))
        .integer("crc32", crc32(d.data(), d.size()))
        .integer("free", free_cells)
        .integer("occupied", occupied)
        .integer("unknown", unknown);
}

void describe(Obj& j, const nm::Path_& m) {
    stamp_fields(j, m.header()).integer("poses", static_cast<long long>(m.poses().size()));
    if (!m.poses().empty()) {
        j.arr("first", xyyaw(m.poses().front().pose())).arr("last", xyyaw(m.poses().back().pose()));
        j.str("pose_frame_id", m.poses().front().header().frame_id());
    }
}

void describe_twist(Obj& j, const gm::Twist_& t) {
    j.arr("linear", {t.linear().x(), t.linear().y(), t.linear().z()})
        .arr("angular", {t.angular().x(), t.angular().y(), t.angular().z()});
}

void describe(Obj& j, const gm::Twist_& m) { describe_twist(j, m); }

void describe(Obj& j, const gm::TwistStamped_& m) {
    stamp_fields(j, m.header());
    describe_twist(j, m.twist());
}

void describe(Obj& j, const visualization_msgs::msg::dds_::MarkerArray_& m) {
    std::set<std::string> ns;
    long long points = 0;
    std::string frame;
    for (const auto& mk : m.markers()) {
        ns.insert(mk.ns());
        points += static_cast<long long>(mk.points().size());
        if (frame.empty()) frame = mk.header().frame_id();
    }
    std::string names = "[";
    for (const auto& n : ns) names += (names.size() > 1 ? "," : "") + jstr(n);
    j.str("frame_id", frame).integer("markers", static_cast<long long>(m.markers().size()));
    j.raw("ns", names + "]").integer("points", points);
    if (!m.markers().empty())
        j.integer("stamp_sec", m.markers().front().header().stamp().sec())
            .integer("stamp_nanosec", m.markers().front().header().stamp().nanosec());
}

void describe(Obj& j, const gm::PoseStamped_& m) { stamp_fields(j, m.header()).arr("pose", xyyaw(m.pose())); }

void describe(Obj& j, const gm::PoseWithCovarianceStamped_& m) {
    stamp_fields(j, m.header()).arr("pose", xyyaw(m.pose().pose()));
}

void describe(Obj& j, const nm::Odometry_& m) {
    stamp_fields(j, m.header()).str("child_frame_id", m.child_frame_id()).arr("pose", xyyaw(m.pose().pose()));
    describe_twist(j, m.twist().twist());
}

void describe(Obj& j, const sensor_msgs::msg::dds_::LaserScan_& m) {
    stamp_fields(j, m.header())
        .integer("ranges", static_cast<long long>(m.ranges().size()))
        .num("angle_min", m.angle_min())
        .num("angle_max", m.angle_max())
        .num("angle_increment", m.angle_increment())
        .num("range_min", m.range_min())
        .num("range_max", m.range_max());
}

void describe(Obj& j, const tf2_msgs::msg::dds_::TFMessage_& m) {
    std::string list = "[";
    for (const auto& t : m.transforms()) {
        const auto& tr = t.transform();
        Obj e;
        e.str("parent", t.header().frame_id())
            .str("child", t.child_frame_id())
            .integer("stamp_sec", t.header().stamp().sec())
            .integer("stamp_nanosec", t.header().stamp().nanosec())
            .arr("xyyaw", {tr.translation().x(), tr.translation().y(), yaw_of(tr.rotation())});
        list += (list.size() > 1 ? "," : "") + e.text();
    }
    j.raw("transforms", list + "]");
}

void describe(Obj& j, const rosgraph_msgs::msg::dds_::Clock_& m) {
    j.integer("stamp_sec", m.clock().sec()).integer("stamp_nanosec", m.clock().nanosec());
}

// ---- DDS -----------------------------------------------------------------------------------

enum class Qos { Default, Map, SensorData, Tf };

// ROS 2's profiles: the default (RELIABLE, VOLATILE, KEEP_LAST 10), /map's (RELIABLE,
// TRANSIENT_LOCAL, KEEP_LAST 1), a BEST_EFFORT reader that matches either kind of
// sensor publisher, and tf2's (KEEP_LAST 100).
template <typename Q>
void apply(Q& q, Qos kind) {
    q.reliability().kind = kind == Qos::SensorData ? fdds::BEST_EFFORT_RELIABILITY_QOS : fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = kind == Qos::Map ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = kind == Qos::Map ? 1 : (kind == Qos::Tf ? 100 : (kind == Qos::SensorData ? 5 : 10));
    // Unbounded types (a map's data) grow their buffers as rmw_fastrtps does.
    q.endpoint().history_memory_policy = frtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
    q.data_sharing().off();
}

std::string dds_topic(const std::string& ros_topic) {
    return "rt" + (ros_topic.empty() || ros_topic[0] != '/' ? "/" + ros_topic : ros_topic);
}

fdds::DomainParticipant* make_participant(int domain) {
    fdds::DomainParticipantQos q;
    q.name("dpp_ros2_peer");
    // Loopback only: no built-in transports (shared memory, UDP on every interface), one UDPv4
    // transport on 127.0.0.1, unicast discovery to 127.0.0.1, no multicast locator at all.
    q.transport().use_builtin_transports = false;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    // Initial peers on ports of participant ids 0..31 (Cyclone's MaxAutoParticipantIndex).
    udp->maxInitialPeersRange = 32;
    // Larger socket buffers keep a 16 MB map's fragments from overflowing the receiver (the
    // kernel caps them at net.core.[rw]mem_max).
    udp->sendBufferSize = 4 * 1024 * 1024;
    udp->receiveBufferSize = 4 * 1024 * 1024;
    q.transport().user_transports.push_back(udp);
    frtps::Locator_t lo;
    lo.kind = LOCATOR_KIND_UDPv4;
    frtps::IPLocator::setIPv4(lo, 127, 0, 0, 1);  // port 0: the well-known port of the participant id
    q.wire_protocol().builtin.metatrafficUnicastLocatorList.push_back(lo);
    q.wire_protocol().builtin.initialPeersList.push_back(lo);
    q.wire_protocol().default_unicast_locator_list.push_back(lo);
    auto* p = fdds::DomainParticipantFactory::get_instance()->create_participant(
        static_cast<fdds::DomainId_t>(domain), q);
    if (p == nullptr) throw std::runtime_error("cannot create a participant on domain " + std::to_string(domain));
    return p;
}

struct Endpoint {
    std::string topic;
    std::string type;
    std::atomic<long long> count{0};
    std::atomic<int> matched{0};
};

class Writer : public fdds::DataWriterListener {
  public:
    Endpoint ep;
    fdds::DataWriter* writer = nullptr;
    std::atomic<bool> new_match{false};
    void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
        ep.matched = s.current_count;
        if (s.current_count_change > 0) new_match = true;
        log("writer " + ep.topic + " matched " + std::to_string(s.current_count));
    }
    void write(void* sample) {
        if (writer->write(sample)) ++ep.count;
    }
};

class Reader : public fdds::DataReaderListener {
  public:
    Endpoint ep;
    std::function<void(fdds::DataReader*)> take;
    std::condition_variable* wake = nullptr;
    void on_data_available(fdds::DataReader* r) override {
        take(r);
        wake->notify_all();
    }
    void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
        ep.matched = s.current_count;
        log("reader " + ep.topic + " matched " + std::to_string(s.current_count));
    }
};

template <typename T>
std::function<void(fdds::DataReader*)> taker(Reader* self) {
    return [self](fdds::DataReader* r) {
        T msg;
        fdds::SampleInfo info;
        while (r->take_next_sample(&msg, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) continue;  // a writer that left, not a message
            // Counted after the line is out, so that the summary always comes last.
            long long n = self->ep.count + 1;
            Obj j;
            j.str("topic", self->ep.topic).str("type", self->ep.type).integer("n", n).num("t", elapsed());
            describe(j, msg);
            emit(j.text());
            self->ep.count = n;
        }
    };
}

struct TypeInfo {
    std::string ros_type;
    std::function<fdds::TopicDataType*()> make;
    std::function<std::function<void(fdds::DataReader*)>(Reader*)> taker;
    Qos qos;
};

template <typename T, typename P>
TypeInfo type_info(const std::string& ros_type, Qos qos) {
    return {ros_type, [] { return new P(); }, [](Reader* r) { return taker<T>(r); }, qos};
}

const std::map<std::string, TypeInfo>& types() {
    static const std::map<std::string, TypeInfo> table = {
        {"nav_msgs/msg/OccupancyGrid", type_info<nm::OccupancyGrid_, nm::OccupancyGrid_PubSubType>("nav_msgs/msg/OccupancyGrid", Qos::Map)},
        {"nav_msgs/msg/Path", type_info<nm::Path_, nm::Path_PubSubType>("nav_msgs/msg/Path", Qos::Default)},
        {"nav_msgs/msg/Odometry", type_info<nm::Odometry_, nm::Odometry_PubSubType>("nav_msgs/msg/Odometry", Qos::SensorData)},
        {"geometry_msgs/msg/Twist", type_info<gm::Twist_, gm::Twist_PubSubType>("geometry_msgs/msg/Twist", Qos::Default)},
        {"geometry_msgs/msg/TwistStamped", type_info<gm::TwistStamped_, gm::TwistStamped_PubSubType>("geometry_msgs/msg/TwistStamped", Qos::Default)},
        {"geometry_msgs/msg/PoseStamped", type_info<gm::PoseStamped_, gm::PoseStamped_PubSubType>("geometry_msgs/msg/PoseStamped", Qos::Default)},
        {"geometry_msgs/msg/PoseWithCovarianceStamped", type_info<gm::PoseWithCovarianceStamped_, gm::PoseWithCovarianceStamped_PubSubType>("geometry_msgs/msg/PoseWithCovarianceStamped", Qos::Default)},
        {"visualization_msgs/msg/MarkerArray", type_info<visualization_msgs::msg::dds_::MarkerArray_, visualization_msgs::msg::dds_::MarkerArray_PubSubType>("visualization_msgs/msg/MarkerArray", Qos::Default)},
        {"sensor_msgs/msg/LaserScan", type_info<sensor_msgs::msg::dds_::LaserScan_, sensor_msgs::msg::dds_::LaserScan_PubSubType>("sensor_msgs/msg/LaserScan", Qos::SensorData)},
        {"tf2_msgs/msg/TFMessage", type_info<tf2_msgs::msg::dds_::TFMessage_, tf2_msgs::msg::dds_::TFMessage_PubSubType>("tf2_msgs/msg/TFMessage", Qos::Tf)},
        {"rosgraph_msgs/msg/Clock", type_info<rosgraph_msgs::msg::dds_::Clock_, rosgraph_msgs::msg::dds_::Clock_PubSubType>("rosgraph_msgs/msg/Clock", Qos::SensorData)},
    };
    return table;
}

// The type a topic has unless --expect names one: by its last name, as ROS 2 systems name them.
std::string default_type(const std::string& topic) {
    static const std::map<std::string, std::string> by_name = {
        {"map", "nav_msgs/msg/OccupancyGrid"},     {"plan", "nav_msgs/msg/Path"},
        {"odom", "nav_msgs/msg/Odometry"},         {"cmd_vel", "geometry_msgs/msg/Twist"},
        {"goal_pose", "geometry_msgs/msg/PoseStamped"},
        {"initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped"},
        {"markers", "visualization_msgs/msg/MarkerArray"},
        {"scan", "sensor_msgs/msg/LaserScan"},     {"tf", "tf2_msgs/msg/TFMessage"},
        {"tf_static", "tf2_msgs/msg/TFMessage"},   {"clock", "rosgraph_msgs/msg/Clock"},
    };
    std::string last = topic.substr(topic.rfind('/') + 1);
    auto it = by_name.find(last);
    if (it == by_name.end())
        throw InputError("--expect: no default type for " + topic + " (write " + topic + ":pkg/msg/Type)");
    return it->second;
}

class Peer {
  public:
    explicit Peer(const Options& o) : o_(o), participant_(make_participant(o.domain)) {
        publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
        subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    }

    ~Peer() {
        participant_->delete_contained_entities();
        fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    }

    Writer* writer(const std::string& published, const std::string& ros_type, Qos qos) {
        auto renamed = o_.remap.find(published);
        const std::string ros_topic = renamed == o_.remap.end() ? published : renamed->second;
        auto w = std::make_unique<Writer>();
        w->ep.topic = ros_topic;
        w->ep.type = ros_type;
        fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
        apply(q, qos);
        q.publish_mode().kind = fdds::ASYNCHRONOUS_PUBLISH_MODE;  // rmw_fastrtps's default
        // A lost fragment of a big map is resent after the reader's NACK, which follows a
        // heartbeat: every 100 ms rather than the default 3 s.
        q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
        w->writer = publisher_->create_datawriter(topic(ros_topic, ros_type), q, w.get(), fdds::StatusMask::all());
        if (w->writer == nullptr) throw std::runtime_error("cannot create a writer for " + ros_topic);
        writers_.push_back(std::move(w));
        return writers_.back().get();
    }

    Reader* reader(const std::string& ros_topic, const std::string& ros_type, std::condition_variable* wake) {
        const auto& info = types().at(ros_type);
        auto r = std::make_unique<Reader>();
        r->ep.topic = ros_topic;
        r->ep.type = ros_type;
        r->take = info.taker(r.get());
        r->wake = wake;
        fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
        apply(q, info.qos);
        auto* dr = subscriber_->create_datareader(topic(ros_topic, ros_type), q, r.get(), fdds::StatusMask::all());
        if (dr == nullptr) throw std::runtime_error("cannot create a reader for " + ros_topic);
        readers_.push_back(std::move(r));
        return readers_.back().get();
    }

    const std::vector<std::unique_ptr<Writer>>& writers() const { return writers_; }
    const std::vector<std::unique_ptr<Reader>>& readers() const { return readers_; }

  private:
    fdds::Topic* topic(const std::string& ros_topic, const std::string& ros_type) {
        std::string name = dds_topic(ros_topic);
        auto found = topics_.find(name);
        if (found != topics_.end()) return found->second;
        auto it = registered_.find(ros_type);
        if (it == registered_.end()) {
            fdds::TypeSupport ts(types().at(ros_type).make());
            ts.register_type(participant_);
            it = registered_.emplace(ros_type, ts.get_type_name()).first;
        }
        auto* t = participant_->create_topic(name, it->second, fdds::TOPIC_QOS_DEFAULT);
        if (t == nullptr) throw std::runtime_error("cannot create topic " + name);
        topics_[name] = t;
        return t;
    }

    const Options& o_;
    fdds::DomainParticipant* participant_;
    fdds::Publisher* publisher_ = nullptr;
    fdds::Subscriber* subscriber_ = nullptr;
    std::map<std::string, std::string> registered_;
    std::map<std::string, fdds::Topic*> topics_;
    std::vector<std::unique_ptr<Writer>> writers_;
    std::vector<std::unique_ptr<Reader>> readers_;
};

template <typename P, typename T>
std::string cdr_hex(T& msg) {
    P type;
    uint32_t size = type.getSerializedSizeProvider(&msg)();
    frtps::SerializedPayload_t payload(size);
    if (!type.serialize(&msg, &payload)) throw std::runtime_error("serialisation failed");
    std::string hex;
    char buf[3];
    for (uint32_t i = 0; i < payload.length; ++i) {
        std::snprintf(buf, sizeof buf, "%02x", payload.data[i]);
        hex += buf;
    }
    return hex;
}

int dump(const Options& o) {
    const std::string& what = *o.dump;
    auto need = [&](bool given, const char* option) {
        if (!given) throw InputError(std::string("--dump ") + what + " needs " + option);
    };
    std::string type, hex;
    if (what == "map") {
        need(o.map_file.has_value(), "--map");
        auto m = read_map(o);
        type = "nav_msgs/msg/OccupancyGrid";
        hex = cdr_hex<nm::OccupancyGrid_PubSubType>(m);
    } else if (what == "goal") {
        need(o.goal.has_value(), "--goal");
        auto m = goal_msg(o);
        type = "geometry_msgs/msg/PoseStamped";
        hex = cdr_hex<gm::PoseStamped_PubSubType>(m);
    } else if (what == "initialpose") {
        need(o.initialpose.has_value(), "--initialpose");
        auto m = initialpose_msg(o);
        type = "geometry_msgs/msg/PoseWithCovarianceStamped";
        hex = cdr_hex<gm::PoseWithCovarianceStamped_PubSubType>(m);
    } else if (what == "tf") {
        need(o.tf.has_value(), "--tf");
        auto m = tf_msg(o);
        type = "tf2_msgs/msg/TFMessage";
        hex = cdr_hex<tf2_msgs::msg::dds_::TFMessage_PubSubType>(m);
    } else if (what == "twist") {
        need(o.twist.has_value(), "--twist");
        if (o.twist_stamped) {
            auto m = twist_stamped_msg(o);
            type = "geometry_msgs/msg/TwistStamped";
            hex = cdr_hex<gm::TwistStamped_PubSubType>(m);
        } else {
            auto m = twist_msg(o);
            type = "geometry_msgs/msg/Twist";
            hex = cdr_hex<gm::Twist_PubSubType>(m);
        }
    } else if (what == "path") {
        need(o.path.has_value(), "--path");
        auto m = path_msg(o);
        type = "nav_msgs/msg/Path";
        hex = cdr_hex<nm::Path_PubSubType>(m);
    } else {
        throw InputError("--dump is one of map goal initialpose tf twist path, not " + what);
    }
    emit(Obj().str("dump", what).str("type", type).str("cdr", hex).text());
    return 0;
}

int run(const Options& o) {
    std::vector<std::pair<std::string, std::string>> expected;
    for (const auto& e : o.expect) {
        auto colon = e.find(':');
        std::string topic = e.substr(0, colon);
        std::string type = colon == std::string::npos ? default_type(topic) : e.substr(colon + 1);
        if (types().count(type) == 0) throw InputError("--expect: the peer does not subscribe " + type);
        expected.emplace_back(topic, type);
    }
    std::optional<nm::OccupancyGrid_> map;
    if (o.map_file) map = read_map(o);  // bad input is reported before any DDS traffic

    std::mutex mu;
    std::condition_variable wake;
    Peer peer(o);
    std::vector<Reader*> readers;
    for (const auto& [topic, type] : expected) readers.push_back(peer.reader(topic, type, &wake));

    // Volatile topics: published once a subscriber has matched and settled (a sample sent at
    // the instant of discovery can be missed by a reader that has not yet matched the writer),
    // then again every --repeat-ms if given; /tf and /cmd_vel are streams at --rate.
    struct Once {
        Writer* w;
        std::function<void()> publish;
        std::optional<Clock::time_point> due;
    };
    std::vector<Once> once;
    if (o.goal) {
        auto* w = peer.writer("/goal_pose", "geometry_msgs/msg/PoseStamped", Qos::Default);
        once.push_back({w, [&o, w] { auto m = goal_msg(o); w->write(&m); }, {}});
    }
    if (o.initialpose) {
        auto* w = peer.writer("/initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped", Qos::Default);
        once.push_back({w, [&o, w] { auto m = initialpose_msg(o); w->write(&m); }, {}});
    }
    if (o.path) {
        auto* w = peer.writer("/plan", "nav_msgs/msg/Path", Qos::Default);
        once.push_back({w, [&o, w] { auto m = path_msg(o); w->write(&m); }, {}});
    }
    std::vector<std::function<void()>> streams;
    if (o.tf) {
        auto* w = peer.writer("/tf", "tf2_msgs/msg/TFMessage", Qos::Tf);
        streams.emplace_back([&o, w] { auto m = tf_msg(o); w->write(&m); });
    }
    if (o.twist) {
        if (o.twist_stamped) {
            auto* w = peer.writer("/cmd_vel", "geometry_msgs/msg/TwistStamped", Qos::Default);
            streams.emplace_back([&o, w] { auto m = twist_stamped_msg(o); w->write(&m); });
        } else {
            auto* w = peer.writer("/cmd_vel", "geometry_msgs/msg/Twist", Qos::Default);
            streams.emplace_back([&o, w] { auto m = twist_msg(o); w->write(&m); });
        }
    }

    auto deadline = start_time + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.timeout));
    auto map_due = start_time + std::chrono::milliseconds(o.map_late_ms);
    Writer* map_writer = nullptr;
    auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / o.rate));
    auto next_stream = Clock::now();
    auto done = [&] {
        for (auto* r : readers)
            if (r->ep.count < o.count) return false;
        return true;
    };
    bool ok = false;
    while (!stop_requested) {
        auto now = Clock::now();
        if (!expected.empty() && done()) {
            ok = true;
            break;
        }
        if (now >= deadline) {
            ok = expected.empty();  // a peer that only publishes has nothing to miss
            break;
        }
        if (map && map_writer == nullptr && now >= map_due) {
            // Created late too, so that "late" is a writer joining after its readers.
            map_writer = peer.writer("/map", "nav_msgs/msg/OccupancyGrid", Qos::Map);
            map->header().stamp(stamp_now(o));
            map->info().map_load_time(map->header().stamp());
            map_writer->write(&*map);
            log("published /map");
        }
        for (auto& item : once) {
            if (item.w->new_match.exchange(false)) item.due = now + std::chrono::milliseconds(o.settle_ms);
            if (item.due && now >= *item.due) {
                item.publish();
                item.due.reset();
                if (o.repeat_ms > 0) item.due = now + std::chrono::milliseconds(o.repeat_ms);
            }
        }
        if (!streams.empty() && now >= next_stream) {
            for (auto& s : streams) s();
            next_stream = now + period;
        }
        std::unique_lock<std::mutex> lock(mu);
        wake.wait_for(lock, std::chrono::milliseconds(10));
    }

    if (stop_requested) ok = expected.empty() || done();  // stopped by SIGINT or SIGTERM
    Obj received, matched, published;
    for (auto* r : readers) {
        received.integer(r->ep.topic, r->ep.count);
        matched.integer(r->ep.topic, r->ep.matched);
    }
    for (const auto& w : peer.writers()) {
        published.integer(w->ep.topic, w->ep.count);
        matched.integer(w->ep.topic, w->ep.matched);
    }
    emit(Obj()
             .raw("summary", "true")
             .raw("ok", ok ? "true" : "false")
             .integer("domain", o.domain)
             .integer("count", o.count)
             .raw("received", received.text())
             .raw("published", published.text())
             .raw("matched", matched.text())
             .num("elapsed", elapsed())
             .raw("timed_out", !ok && !stop_requested ? "true" : "false")
             .text(),
         true);
    return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    start_time = Clock::now();
    std::signal(SIGINT, [](int) { stop_requested = true; });
    std::signal(SIGTERM, [](int) { stop_requested = true; });
    try {
        Options o = parse(argc, argv);
        return o.dump ? dump(o) : run(o);
    } catch (const InputError& e) {
        std::fprintf(stderr, "dpp_ros2_peer: error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "dpp_ros2_peer: %s\n", e.what());
        return 3;
    }
}
