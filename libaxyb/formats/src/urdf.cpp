// URDF robot models (formats.h): read with urdfdom, the chain from a base link to a tip link as an
// AXYB_CHAIN_URDF model, and the calibrated URDF written back into the source document.
//
// TinyXML (urdfdom's own XML parser) reads the text first: it gives the line of malformed XML,
// which urdfdom does not report, and the line of each <joint> element for the chain's errors.
// urdfdom reports its own errors through console_bridge; a handler installed for the duration of
// the parse keeps the first one for the error message instead of printing it.
// No exception leaves this file: every entry point catches.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include "axyb/formats.h"

extern "C" {
#include "common.h"
}

namespace
{

// Keeps urdfdom's first error (console_bridge is process-wide; parsing is done at start-up).
class FirstError : public console_bridge::OutputHandler
{
  public:
    std::string first;
    void log(const std::string &text, console_bridge::LogLevel level, const char *, int) override
    {
        if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first.empty())
            first = text;
    }
};

struct Document {
    TiXmlDocument xml;
    urdf::ModelInterfaceSharedPtr model;
};

// The <joint name="..."> element (direct child of <robot>), or nullptr.
TiXmlElement *joint_element(TiXmlDocument &xml, const std::string &name)
{
    TiXmlElement *robot = xml.RootElement();
    if (robot == nullptr)
        return nullptr;
    for (TiXmlElement *e = robot->FirstChildElement("joint"); e != nullptr;
         e = e->NextSiblingElement("joint")) {
        const char *n = e->Attribute("name");
        if (n != nullptr && name == n)
            return e;
    }
    return nullptr;
}

int joint_line(TiXmlDocument &xml, const std::string &name)
{
    TiXmlElement *e = joint_element(xml, name);
    return e != nullptr ? e->Row() : 0;
}

// urdfdom's messages name the element as "Joint [NAME]" or "Link [NAME]": its line, or 0.
int element_line(TiXmlDocument &xml, const std::string &msg)
{
    static const char *const kinds[2][2] = {{"oint [", "joint"}, {"ink [", "link"}};
    TiXmlElement *robot = xml.RootElement();
    for (const auto &k : kinds) {
        const size_t at = msg.find(k[0]);
        if (at == std::string::npos || robot == nullptr)
            continue;
        const size_t from = at + std::strlen(k[0]), to = msg.find(']', from);
        if (to == std::string::npos)
            continue;
        const std::string name = msg.substr(from, to - from);
        for (TiXmlElement *e = robot->FirstChildElement(k[1]); e != nullptr;
             e = e->NextSiblingElement(k[1])) {
            const char *n = e->Attribute("name");
            if (n != nullptr && name == n)
                return e->Row();
        }
    }
    return 0;
}

// The joint graph must be a tree before urdfdom builds it: a loop (a joint whose child is its
// own ancestor, or itself) would leave urdfdom's shared_ptr links in a cycle, leaked.
axyb_status check_tree(TiXmlDocument &xml, axyb_error *err)
{
    struct Edge {
        std::string parent, joint;
        int line;
    };
    std::map<std::string, Edge> parent_of; // child link -> its parent joint
    TiXmlElement *robot = xml.RootElement();
    for (TiXmlElement *e = robot->FirstChildElement("joint"); e != nullptr;
         e = e->NextSiblingElement("joint")) {
        TiXmlElement *p = e->FirstChildElement("parent"), *c = e->FirstChildElement("child");
        const char *pl = p ? p->Attribute("link") : nullptr,
                   *cl = c ? c->Attribute("link") : nullptr;
        const char *name = e->Attribute("name");
        if (pl == nullptr || cl == nullptr)
            continue; // urdfdom names what is missing
        if (!parent_of.emplace(cl, Edge{pl, name ? name : "", e->Row()}).second)
            return axyb_fmt_error(err, AXYB_EPARSE, e->Row(), -1,
                                  "invalid URDF: link '%.60s' is the child of two joints ('%.60s' "
                                  "and '%.60s')",
                                  cl, parent_of[cl].joint.c_str(), name ? name : "");
    }
    for (const auto &start : parent_of) {
        std::string l = start.first;
        for (size_t steps = 0; steps <= parent_of.size(); ++steps) {
            auto it = parent_of.find(l);
            if (it == parent_of.end())
                break;
            l = it->second.parent;
            if (l == start.first)
                return axyb_fmt_error(err, AXYB_EPARSE, start.second.line, -1,
                                      "invalid URDF: joint '%.60s' closes a loop (link '%.60s' is "
                                      "its own ancestor)",
                                      start.second.joint.c_str(), start.first.c_str());
        }
    }
    return AXYB_OK;
}

// Offset of the first byte that does not start a well-formed UTF-8 sequence (RFC 3629: no
// overlong forms, no surrogates, nothing above U+10FFFF), or len. TinyXML 2.6.2 steps over a
// multi-byte character by its lead byte's length without looking for the terminator, so a
// sequence cut short at the end of the text made it read past the buffer (found by fuzz_urdf):
// a URDF must be UTF-8, and anything else is refused before TinyXML sees it.
size_t utf8_invalid(const unsigned char *p, size_t len)
{
    size_t i = 0;
    while (i < len) {
        const unsigned c = p[i];
        size_t n;
        unsigned lo = 0x80, hi = 0xBF; // the range of the second byte
        if (c < 0x80) {
            ++i;
            continue;
        } else if (c >= 0xC2 && c <= 0xDF)
            n = 1;
        else if (c >= 0xE0 && c <= 0xEF) {
            n = 2;
            lo = c == 0xE0 ? 0xA0 : 0x80;
            hi = c == 0xED ? 0x9F : 0xBF;
        } else if (c >= 0xF0 && c <= 0xF4) {
            n = 3;
            lo = c == 0xF0 ? 0x90 : 0x80;
            hi = c == 0xF4 ? 0x8F : 0xBF;
        } else
            return i;
        if (len - i <= n || p[i + 1] < lo || p[i + 1] > hi)
            return i;
        for (size_t k = 2; k <= n; ++k)
            if ((p[i + k] & 0xC0) != 0x80)
                return i;
        i += n + 1;
    }
    return len;
}

axyb_status load(const char *text, size_t len, Document &doc, axyb_error *err)
{
    if (std::memchr(text, '\0', len) != nullptr)
        return axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "NUL byte in the URDF: not a text file");
    const size_t bad = utf8_invalid(reinterpret_cast<const unsigned char *>(text), len);
    if (bad < len) {
        int line = 1, col = 1;
        for (size_t i = 0; i < bad; ++i, ++col)
            if (text[i] == '\n') {
                ++line;
                col = 0;
            }
        return axyb_fmt_error(err, AXYB_EPARSE, line, -1,
                              "not UTF-8: byte 0x%02X at column %d does not start a well-formed "
                              "UTF-8 character (a URDF must be UTF-8)",
                              static_cast<unsigned char>(text[bad]), col);
    }
    std::string s(text, len);
    // The encoding urdfdom parses with (TinyXML's default), so that both read the same tree.
    doc.xml.Parse(s.c_str(), nullptr, TIXML_DEFAULT_ENCODING);
    if (doc.xml.Error())
        return axyb_fmt_error(err, AXYB_EPARSE, doc.xml.ErrorRow() > 0 ? doc.xml.ErrorRow() : 0, -1,
                              "malformed XML: %.160s (column %d)", doc.xml.ErrorDesc(),
                              doc.xml.ErrorCol());
    TiXmlElement *root = doc.xml.RootElement();
    if (root == nullptr || std::strcmp(root->Value(), "robot") != 0)
        return axyb_fmt_error(err, AXYB_EPARSE, root ? root->Row() : 0, -1,
                              "not a URDF: the root element is <%.40s>, expected <robot>",
                              root ? root->Value() : "");
    axyb_status s_tree = check_tree(doc.xml, err);
    if (s_tree != AXYB_OK)
        return s_tree;
    FirstError handler;
    console_bridge::useOutputHandler(&handler);
    doc.model = urdf::parseURDF(s);
    console_bridge::restorePreviousOutputHandler();
    if (!doc.model)
        return axyb_fmt_error(err, AXYB_EPARSE, element_line(doc.xml, handler.first), -1,
                              "invalid URDF: %.200s",
                              handler.first.empty() ? "urdfdom refused it" : handler.first.c_str());
    return AXYB_OK;
}

void leaves_below(const urdf::LinkConstSharedPtr &link, std::vector<std::string> &out)
{
    if (link->child_links.empty())
        out.push_back(link->name);
    for (const auto &c : link->child_links)
        leaves_below(c, out);
}

// The joints from base to tip, in order (parent first).
axyb_status chain(Document &doc, const axyb_model_options &opt,
                  std::vector<urdf::JointConstSharedPtr> &path, axyb_error *err)
{
    const urdf::ModelInterface &m = *doc.model;
    urdf::LinkConstSharedPtr base = m.getRoot();
    if (opt.base_link != nullptr && opt.base_link[0] != '\0') {
        base = m.getLink(opt.base_link);
        if (!base)
            return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "base link '%.64s' is not in the URDF",
                                  opt.base_link);
    }
    urdf::LinkConstSharedPtr tip;
    if (opt.tip_link != nullptr && opt.tip_link[0] != '\0') {
        tip = m.getLink(opt.tip_link);
        if (!tip)
            return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "tip link '%.64s' is not in the URDF",
                                  opt.tip_link);
    } else {
        std::vector<std::string> leaves;
        leaves_below(base, leaves);
        if (leaves.size() != 1) {
            std::string list;
            for (const auto &l : leaves)
                list += (list.empty() ? "" : ", ") + l;
            return axyb_fmt_error(err, AXYB_EINVAL, 0, -1,
                                  "the URDF has %zu leaf links below '%.40s' (%.120s): choose the "
                                  "flange with the tip link option (--tip-link, tip_link)",
                                  leaves.size(), base->name.c_str(), list.c_str());
        }
        tip = m.getLink(leaves[0]);
    }
    path.clear();
    for (urdf::LinkConstSharedPtr l = tip; l->name != base->name; l = l->getParent()) {
        if (!l->parent_joint)
            return axyb_fmt_error(err, AXYB_EINVAL, 0, -1,
                                  "tip link '%.60s' is not below base link '%.60s'",
                                  tip->name.c_str(), base->name.c_str());
        path.insert(path.begin(), l->parent_joint);
    }
    return AXYB_OK;
}

void transform_from_pose(const urdf::Pose &p, double scale, axyb_transform *out)
{
    double x, y, z, w;
    p.rotation.getQuaternion(x, y, z, w);
    axyb_quat q = {w, x, y, z};
    axyb_quat_to_matrix(&q, out->R);
    out->t[0] = p.position.x * scale;
    out->t[1] = p.position.y * scale;
    out->t[2] = p.position.z * scale;
}

bool movable(const urdf::Joint &j)
{
    return j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS ||
           j.type == urdf::Joint::PRISMATIC;
}

axyb_status check_joint(Document &doc, const urdf::Joint &j, axyb_error *err)
{
    const int line = joint_line(doc.xml, j.name);
    const char *kind = nullptr;
    switch (j.type) {
    case urdf::Joint::FLOATING:
        kind = "floating";
        break;
    case urdf::Joint::PLANAR:
        kind = "planar";
        break;
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
    case urdf::Joint::PRISMATIC:
    case urdf::Joint::FIXED:
        break;
    default:
        kind = "unknown";
    }
    if (kind != nullptr)
        return axyb_fmt_error(err, AXYB_EPARSE, line, -1,
                              "joint '%.60s' is %s: the chain may have revolute, continuous, "
                              "prismatic and fixed joints only",
                              j.name.c_str(), kind);
    if (j.mimic)
        return axyb_fmt_error(err, AXYB_EPARSE, line, -1,
                              "joint '%.60s' mimics '%.60s': a mimic joint in the chain is not "
                              "supported (its value is not a joint column)",
                              j.name.c_str(), j.mimic->joint_name.c_str());
    return AXYB_OK;
}

axyb_status parse(const char *text, size_t len, const axyb_model_options &opt,
                  axyb_robot_model *out, axyb_error *err)
{
    Document doc;
    axyb_status s = load(text, len, doc, err);
    if (s != AXYB_OK)
        return s;
    std::vector<urdf::JointConstSharedPtr> path;
    if ((s = chain(doc, opt, path, err)) != AXYB_OK)
        return s;
    const double scale = 1.0 / opt.length_unit; // URDF lengths are metres
    axyb_robot_model m;
    std::memset(&m, 0, sizeof m);
    std::snprintf(m.name, sizeof m.name, "%.31s", doc.model->getName().c_str());
    m.convention = AXYB_CHAIN_URDF;
    axyb_transform acc; // fixed joints since the last movable one
    axyb_transform_identity(&acc);
    for (const auto &jp : path) {
        const urdf::Joint &j = *jp;
        if ((s = check_joint(doc, j, err)) != AXYB_OK)
            return s;
        axyb_transform o, t;
        transform_from_pose(j.parent_to_joint_origin_transform, scale, &o);
        axyb_transform_compose(&acc, &o, &t);
        if (!movable(j)) {
            acc = t;
            continue;
        }
        const int line = joint_line(doc.xml, j.name);
        if (m.joints == AXYB_MAX_JOINTS)
            return axyb_fmt_error(err, AXYB_EPARSE, line, -1,
                                  "the chain has more than %d movable joints", AXYB_MAX_JOINTS);
        axyb_dh_link &l = m.link[m.joints];
        l.type = j.type == urdf::Joint::PRISMATIC ? AXYB_JOINT_PRISMATIC : AXYB_JOINT_REVOLUTE;
        l.origin = t;
        const double ax[3] = {j.axis.x, j.axis.y, j.axis.z};
        const double n = std::sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
        if (!(n > 0.0) || !std::isfinite(n))
            return axyb_fmt_error(err, AXYB_EPARSE, line, m.joints,
                                  "joint '%.60s' has no usable axis (length %g)", j.name.c_str(),
                                  n);
        for (int k = 0; k < 3; ++k)
            l.axis[k] = ax[k] / n;
        if (j.type != urdf::Joint::CONTINUOUS && j.limits) {
            const double f = l.type == AXYB_JOINT_PRISMATIC ? scale : 1.0;
            l.has_limits = 1;
            l.q_min = j.limits->lower * f;
            l.q_max = j.limits->upper * f;
            if (!(l.q_min <= l.q_max))
                return axyb_fmt_error(err, AXYB_EPARSE, line, m.joints,
                                      "joint '%.60s' limits lower %g > upper %g", j.name.c_str(),
                                      j.limits->lower, j.limits->upper);
        }
        std::snprintf(l.name, sizeof l.name, "%.63s", j.name.c_str());
        m.joints++;
        axyb_transform_identity(&acc);
    }
    if (m.joints == 0)
        return axyb_fmt_error(err, AXYB_EPARSE, 0, -1,
                              "the chain from '%.60s' has no revolute, continuous or prismatic "
                              "joint",
                              path.empty() ? "?" : path.front()->parent_link_name.c_str());
    m.tip = acc;
    axyb_error e;
    if (axyb_model_validate(&m, &e) != AXYB_OK)
        return axyb_fmt_error(err, AXYB_EPARSE, 0, e.index, "%.240s", e.message);
    *out = m;
    return axyb_fmt_clear(err);
}

// URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll). Pitch and yaw from the first column, roll from
// what remains, (Rz(yaw) Ry(pitch))^T R = Rx(roll): near pitch = +-90 deg yaw is ill-conditioned,
// but the roll found after it absorbs its error, so the written rpy gives R back to rounding.
void rpy_from_matrix(const double R[9], double rpy[3])
{
    const double cp = std::hypot(R[0], R[3]);
    const double pitch = std::atan2(-R[6], cp);
    const double yaw = cp > 1e-300 ? std::atan2(R[3], R[0]) : 0.0;
    const double cy = std::cos(yaw), sy = std::sin(yaw), c = std::cos(pitch), s = std::sin(pitch);
    // Rows 1 and 2 of (Rz Ry)^T: Rz Ry = [[cy c, -sy, cy s], [sy c, cy, sy s], [-s, 0, c]].
    const double r1[3] = {-sy, cy, 0.0}, r2[3] = {cy * s, sy * s, c};
    // Rx(roll) = [[1, 0, 0], [0, cr, -sr], [0, sr, cr]]: sr = (row 2) . (column 1 of R), cr = (row
    // 1) . (column 1 of R).
    const double sr = r2[0] * R[1] + r2[1] * R[4] + r2[2] * R[7];
    const double cr = r1[0] * R[1] + r1[1] * R[4] + r1[2] * R[7];
    rpy[0] = std::atan2(sr, cr);
    rpy[1] = pitch;
    rpy[2] = yaw;
}

std::string triple(const double v[3])
{
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g", v[0], v[1], v[2]);
    return buf;
}

// Sets <origin xyz rpy> of a <joint> element (lengths back in metres), adding one if missing.
void set_origin(TiXmlElement *joint, const axyb_transform &t, double unit)
{
    TiXmlElement *o = joint->FirstChildElement("origin");
    if (o == nullptr) {
        TiXmlElement fresh("origin");
        o = joint->InsertEndChild(fresh)->ToElement();
    }
    double xyz[3] = {t.t[0] * unit, t.t[1] * unit, t.t[2] * unit}, rpy[3];
    rpy_from_matrix(t.R, rpy);
    o->SetAttribute("xyz", triple(xyz));
    o->SetAttribute("rpy", triple(rpy));
}

void set_axis(TiXmlElement *joint, const double axis[3])
{
    TiXmlElement *a = joint->FirstChildElement("axis");
    if (a == nullptr) {
        TiXmlElement fresh("axis");
        a = joint->InsertEndChild(fresh)->ToElement();
    }
    a->SetAttribute("xyz", triple(axis));
}

axyb_status write(const char *text, size_t len, const axyb_model_options &opt,
                  const axyb_robot_model &cal, std::string &result, axyb_error *err)
{
    if (cal.convention != AXYB_CHAIN_URDF)
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1,
                              "a calibrated URDF needs a URDF (chain) model; a DH model is "
                              "written as an INI model");
    axyb_status s = axyb_model_validate(&cal, err);
    if (s != AXYB_OK)
        return s;
    Document doc;
    if ((s = load(text, len, doc, err)) != AXYB_OK)
        return s;
    std::vector<urdf::JointConstSharedPtr> path;
    if ((s = chain(doc, opt, path, err)) != AXYB_OK)
        return s;
    const double scale = 1.0 / opt.length_unit;
    axyb_transform acc; // fixed joints since the last movable one, in the model's unit
    axyb_transform_identity(&acc);
    int k = 0;
    const urdf::Joint *last_fixed = nullptr;
    axyb_transform before_last_fixed;
    axyb_transform_identity(&before_last_fixed);
    for (const auto &jp : path) {
        const urdf::Joint &j = *jp;
        if ((s = check_joint(doc, j, err)) != AXYB_OK)
            return s;
        axyb_transform o, t;
        transform_from_pose(j.parent_to_joint_origin_transform, scale, &o);
        if (!movable(j)) {
            before_last_fixed = acc;
            last_fixed = &j;
            axyb_transform_compose(&acc, &o, &t);
            acc = t;
            continue;
        }
        // The model keeps the first 63 characters of a name.
        if (k >= cal.joints ||
            j.name.compare(0, sizeof cal.link[k].name - 1, cal.link[k].name) != 0)
            return axyb_fmt_error(err, AXYB_EINVAL, 0, k,
                                  "the model's joint %d ('%.60s') is not the URDF chain's joint "
                                  "'%.60s': the model does not come from this URDF",
                                  k + 1, k < cal.joints ? cal.link[k].name : "", j.name.c_str());
        const axyb_dh_link &l = cal.link[k];
        // The calibrated joint origin with the joint offset folded in (M(q + offset) =
        // M(offset) M(q) about or along the same axis), after the fixed joints before it.
        axyb_transform off, tmp, inv, origin;
        axyb_transform_identity(&off);
        if (l.type == AXYB_JOINT_REVOLUTE)
            axyb_rotation_from_axis_angle(l.axis, l.theta, off.R);
        else
            for (int c = 0; c < 3; ++c)
                off.t[c] = l.d * l.axis[c];
        axyb_transform_compose(&l.origin, &off, &tmp);
        axyb_transform_inverse(&acc, &inv);
        axyb_transform_compose(&inv, &tmp, &origin);
        TiXmlElement *e = joint_element(doc.xml, j.name);
        if (e == nullptr)
            return axyb_fmt_error(err, AXYB_EPARSE, 0, k, "joint '%.60s' not found in the XML",
                                  j.name.c_str());
        set_origin(e, origin, opt.length_unit);
        set_axis(e, l.axis);
        axyb_transform_identity(&acc);
        last_fixed = nullptr;
        ++k;
    }
    if (k != cal.joints)
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1,
                              "the model has %d joints, the URDF chain %d: the model does not "
                              "come from this URDF",
                              cal.joints, k);
    // The tip: the last fixed joint after the last movable one carries the correction.
    axyb_transform inv, origin;
    if (last_fixed != nullptr) {
        axyb_transform_inverse(&before_last_fixed, &inv);
        axyb_transform_compose(&inv, &cal.tip, &origin);
        TiXmlElement *e = joint_element(doc.xml, last_fixed->name);
        if (e == nullptr)
            return axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "joint '%.60s' not found in the XML",
                                  last_fixed->name.c_str());
        set_origin(e, origin, opt.length_unit);
    } else {
        double dev = 0.0;
        static const double I[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
        for (int c = 0; c < 9; ++c)
            dev = std::fmax(dev, std::fabs(cal.tip.R[c] - I[c]));
        for (int c = 0; c < 3; ++c)
            dev = std::fmax(dev, std::fabs(cal.tip.t[c] * opt.length_unit));
        if (dev > 1e-12)
            return axyb_fmt_error(err, AXYB_EINVAL, 0, -1,
                                  "the calibrated tip is not the identity but the URDF has no "
                                  "fixed joint after the last movable joint to carry it");
    }
    TiXmlPrinter printer;
    printer.SetIndent("  ");
    doc.xml.Accept(&printer);
    result = printer.Str();
    return AXYB_OK;
}

} // namespace

extern "C" {

axyb_status axyb_urdf_parse(const char *text, size_t len, const axyb_model_options *opt,
                            axyb_robot_model *out, axyb_error *err)
{
    axyb_fmt_clear(err);
    if (out == nullptr || (text == nullptr && len > 0))
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "axyb_urdf_parse: NULL argument");
    axyb_model_options o;
    axyb_model_options_default(&o);
    if (opt != nullptr)
        o = *opt;
    if (!(o.length_unit > 0.0) || !std::isfinite(o.length_unit))
        return axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "length unit %g m is not positive",
                              o.length_unit);
    try {
        return parse(text != nullptr ? text : "", len, o, out, err);
    } catch (const std::bad_alloc &) {
        return axyb_fmt_error(err, AXYB_ENOMEM, 0, -1, "out of memory");
    } catch (const std::exception &ex) {
        return axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "invalid URDF: %.200s", ex.what());
    }
}

char *axyb_urdf_write_calibrated(const char *text, size_t len, const axyb_model_options *opt,
                                 const axyb_robot_model *model, axyb_error *err)
{
    axyb_fmt_clear(err);
    if (model == nullptr || (text == nullptr && len > 0)) {
        axyb_fmt_error(err, AXYB_EINVAL, 0, -1, "axyb_urdf_write_calibrated: NULL argument");
        return nullptr;
    }
    axyb_model_options o;
    axyb_model_options_default(&o);
    if (opt != nullptr)
        o = *opt;
    try {
        std::string s;
        if (write(text != nullptr ? text : "", len, o, *model, s, err) != AXYB_OK)
            return nullptr;
        char *out = static_cast<char *>(std::malloc(s.size() + 1));
        if (out == nullptr) {
            axyb_fmt_error(err, AXYB_ENOMEM, 0, -1, "out of memory");
            return nullptr;
        }
        std::memcpy(out, s.c_str(), s.size() + 1);
        return out;
    } catch (const std::bad_alloc &) {
        axyb_fmt_error(err, AXYB_ENOMEM, 0, -1, "out of memory");
    } catch (const std::exception &ex) {
        axyb_fmt_error(err, AXYB_EPARSE, 0, -1, "invalid URDF: %.200s", ex.what());
    }
    return nullptr;
}

} // extern "C"
