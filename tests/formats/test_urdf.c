/* Robot models from URDF (axyb_urdf_parse), the one loader (axyb_model_load), the INI model's
 * length unit, beta and limit keys, and both writers (INI, calibrated URDF) by round trip.
 * The URDF FK is checked against chains multiplied out here from the files' numbers with
 * elementary transforms, and the UR-shaped file against the built-in ur5e. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "axyb/axyb.h"
#include "axyb/formats.h"

#define MODELS AXYB_SOURCE_DIR "/tests/models/"

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)n, f), (size_t)n);
    buf[n] = '\0';
    fclose(f);
    *len = (size_t)n;
    return buf;
}

typedef double mat4[4][4];

static void mat_identity(mat4 m)
{
    memset(m, 0, sizeof(mat4));
    for (int i = 0; i < 4; i++)
        m[i][i] = 1.0;
}

static void mat_mul(mat4 a, mat4 b)
{
    mat4 r;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            r[i][j] = 0.0;
            for (int k = 0; k < 4; k++)
                r[i][j] += a[i][k] * b[k][j];
        }
    memcpy(a, r, sizeof(mat4));
}

/* a = a * Rot(unit axis u, t) (Rodrigues, written out). */
static void rot(mat4 a, double ux, double uy, double uz, double t)
{
    const double c = cos(t), s = sin(t), v = 1.0 - c;
    mat4 m;
    mat_identity(m);
    m[0][0] = c + ux * ux * v, m[0][1] = ux * uy * v - uz * s, m[0][2] = ux * uz * v + uy * s;
    m[1][0] = uy * ux * v + uz * s, m[1][1] = c + uy * uy * v, m[1][2] = uy * uz * v - ux * s;
    m[2][0] = uz * ux * v - uy * s, m[2][1] = uz * uy * v + ux * s, m[2][2] = c + uz * uz * v;
    mat_mul(a, m);
}

static void trans(mat4 a, double x, double y, double z)
{
    mat4 m;
    mat_identity(m);
    m[0][3] = x, m[1][3] = y, m[2][3] = z;
    mat_mul(a, m);
}

/* A URDF <origin xyz rpy>: translation, then Rz(yaw) Ry(pitch) Rx(roll); xyz in metres, the
 * matrix in mm (scale 1000). */
static void origin(mat4 a, double x, double y, double z, double r, double p, double w)
{
    trans(a, 1000 * x, 1000 * y, 1000 * z);
    rot(a, 0, 0, 1, w);
    rot(a, 0, 1, 0, p);
    rot(a, 1, 0, 0, r);
}

/* The FK of tests/models/chain.urdf multiplied out from its numbers (mm). */
static void chain_by_hand(const double q[4], mat4 T)
{
    mat_identity(T);
    origin(T, 0.1, 0.2, 0.3, 0.1, 0.2, 0.3); /* fix0 */
    origin(T, 0, 0, 0.25, 0, 0, 0.5);        /* j1 */
    rot(T, 0, 0, 1, q[0]);
    origin(T, 0.05, 0, 0, M_PI / 2, 0, 0); /* j2 */
    rot(T, 0, 1, 0, q[1]);
    origin(T, 0.3, 0.01, -0.02, 0, 0.3, 0); /* fix1 */
    origin(T, 0, 0, 0.1, 0, 0, 0);          /* j3, prismatic along (1 1 0)/sqrt 2 */
    trans(T, q[2] * M_SQRT1_2, q[2] * M_SQRT1_2, 0);
    origin(T, 0.01, 0.02, 0.03, -0.4, 0.7, 1.1); /* j4, axis (0.6 0 0.8) */
    rot(T, 0.6, 0, 0.8, q[3]);
    origin(T, 0, 0, 0.08, 0, 0, 0.785); /* flange_joint */
    origin(T, 0, 0, 0.02, 0, 0, 0);     /* tool_joint */
}

static double fk_diff(const axyb_robot_model *m, const double *q, mat4 T)
{
    axyb_transform B;
    axyb_error err;
    assert_int_equal(axyb_fk(m, q, (size_t)m->joints, &B, &err), AXYB_OK);
    double d = 0.0;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            d = fmax(d, fabs(B.R[3 * i + j] - T[i][j]));
        d = fmax(d, fabs(B.t[i] - T[i][3]) / 1000.0); /* lengths relative to 1 m */
    }
    return d;
}

static double fk_diff_models(const axyb_robot_model *a, const axyb_robot_model *b, const double *q,
                             double scale)
{
    axyb_transform A, B;
    axyb_error err;
    assert_int_equal(axyb_fk(a, q, (size_t)a->joints, &A, &err), AXYB_OK);
    assert_int_equal(axyb_fk(b, q, (size_t)b->joints, &B, &err), AXYB_OK);
    double d = 0.0;
    for (int k = 0; k < 9; k++)
        d = fmax(d, fabs(A.R[k] - B.R[k]));
    for (int k = 0; k < 3; k++)
        d = fmax(d, fabs(A.t[k] - B.t[k]) / scale);
    return d;
}

static uint64_t rng = 0x2545F4914F6CDD1Dull;
static double uniform(double lo, double hi)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * ((double)(rng >> 11) / 9007199254740992.0);
}

static void chain_urdf(void **state)
{
    (void)state;
    size_t len;
    char *text = slurp(MODELS "chain.urdf", &len);
    axyb_model_options opt;
    axyb_model_options_default(&opt);
    axyb_robot_model m;
    axyb_error err;
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_OK);
    assert_int_equal(m.convention, AXYB_CHAIN_URDF);
    assert_int_equal(m.joints, 4);
    assert_string_equal(m.name, "testchain");
    assert_string_equal(m.link[0].name, "j1");
    assert_string_equal(m.link[1].name, "j2");
    assert_string_equal(m.link[2].name, "j3");
    assert_string_equal(m.link[3].name, "j4");
    assert_int_equal(m.link[2].type, AXYB_JOINT_PRISMATIC);
    /* Limits: revolute kept in rad, continuous none, prismatic scaled to mm. */
    assert_true(m.link[0].has_limits && m.link[0].q_min == -2.0 && m.link[0].q_max == 2.0);
    assert_false(m.link[1].has_limits);
    assert_true(m.link[2].has_limits && m.link[2].q_min == 0.0 &&
                fabs(m.link[2].q_max - 500.0) < 1e-12);
    assert_true(m.link[3].has_limits && m.link[3].q_max == 3.0);
    for (int k = 0; k < 200; k++) {
        const double q[4] = {uniform(-2, 2), uniform(-7, 7), uniform(0, 500), uniform(-3, 3)};
        mat4 T;
        chain_by_hand(q, T);
        assert_true(fk_diff(&m, q, T) < 1e-12);
    }
    /* The same file for data in metres: every length / 1000, the same pose. */
    axyb_robot_model mm = m;
    opt.length_unit = 1.0;
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_OK);
    assert_true(fabs(m.link[2].q_max - 0.5) < 1e-15);
    const double q_mm[4] = {0.3, -1.0, 250.0, 0.7}, q_m[4] = {0.3, -1.0, 0.25, 0.7};
    axyb_transform A, B;
    assert_int_equal(axyb_fk(&mm, q_mm, 4, &A, &err), AXYB_OK);
    assert_int_equal(axyb_fk(&m, q_m, 4, &B, &err), AXYB_OK);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(A.t[k] / 1000.0 - B.t[k]) < 1e-14);
    /* The loader takes it by extension and by content. */
    axyb_model_options_default(&opt);
    assert_true(axyb_model_is_urdf("robot.urdf", "", 0));
    assert_true(axyb_model_is_urdf("robot.model", " \n<robot/>", 10));
    assert_false(axyb_model_is_urdf("robot.ini", "[robot]", 7));
    assert_int_equal(axyb_model_load("x", text, len, &opt, &m, &err), AXYB_OK);
    assert_int_equal(m.convention, AXYB_CHAIN_URDF);
    /* A sub-chain: from l1 to l4 only j2, j3, j4 move; the tip is identity. */
    opt.base_link = "l1";
    opt.tip_link = "l4";
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_OK);
    assert_int_equal(m.joints, 3);
    assert_string_equal(m.link[0].name, "j2");
    free(text);
}

static void ur_shaped_urdf(void **state)
{
    (void)state;
    size_t len;
    char *text = slurp(MODELS "ur5e_like.urdf", &len);
    axyb_model_options opt;
    axyb_model_options_default(&opt);
    axyb_robot_model m, ur;
    axyb_error err;
    /* world root, leaves base, ee_link, tool0: the error names them and the option to use. */
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_EINVAL);
    assert_non_null(strstr(err.message, "3 leaf links below 'world'"));
    assert_non_null(strstr(err.message, "base"));
    assert_non_null(strstr(err.message, "ee_link"));
    assert_non_null(strstr(err.message, "tool0"));
    assert_non_null(strstr(err.message, "--tip-link"));
    opt.tip_link = "nosuch";
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_EINVAL);
    assert_non_null(strstr(err.message, "'nosuch' is not in the URDF"));
    opt.base_link = "shoulder_link";
    opt.tip_link = "base";
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_EINVAL);
    assert_non_null(strstr(err.message, "not below"));
    /* base_link .. tool0 is UR's DH table: the built-in ur5e, limits and names kept. */
    opt.base_link = "base_link";
    opt.tip_link = "tool0";
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_OK);
    assert_int_equal(m.joints, 6);
    assert_string_equal(m.link[0].name, "shoulder_pan_joint");
    assert_string_equal(m.link[5].name, "wrist_3_joint");
    assert_true(m.link[2].has_limits && fabs(m.link[2].q_max - M_PI) < 1e-15);
    assert_int_equal(axyb_model_builtin("ur5e", &ur, &err), AXYB_OK);
    for (int k = 0; k < 100; k++) {
        double q[6];
        for (int j = 0; j < 6; j++)
            q[j] = uniform(-M_PI, M_PI);
        assert_true(fk_diff_models(&m, &ur, q, 1000.0) < 1e-12);
    }
    /* From the world root: T_world_base_link (xyz 0.5 -0.25 0.8, yaw 90 deg) in front. */
    opt.base_link = NULL;
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_OK);
    const double q[6] = {0.1, -0.7, 1.2, 0.3, -0.4, 2.0};
    axyb_transform A, B;
    assert_int_equal(axyb_fk(&m, q, 6, &A, &err), AXYB_OK);
    assert_int_equal(axyb_fk(&ur, q, 6, &B, &err), AXYB_OK);
    /* A = W B, W = Trans(500, -250, 800) Rz(90 deg): x' = -y, y' = x. */
    assert_true(fabs(A.t[0] - (500.0 - B.t[1])) < 1e-9);
    assert_true(fabs(A.t[1] - (-250.0 + B.t[0])) < 1e-9);
    assert_true(fabs(A.t[2] - (800.0 + B.t[2])) < 1e-9);
    free(text);
}

/* The ROS-Industrial-shaped UR5e: base_link..tool0 = Rz(pi) (base_link is REP-103, the
 * controller's base is turned by pi) times UR's DH table, to the rounding the file itself
 * carries (pi/2 written as 1.570796327, offsets of 2e-11 m). */
static void ros_ur_urdf(void **state)
{
    (void)state;
    size_t len;
    char *text = slurp(MODELS "ur5e_ros.urdf", &len);
    axyb_model_options opt;
    axyb_model_options_default(&opt);
    axyb_robot_model m, ur;
    axyb_error err;
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_EINVAL);
    assert_non_null(strstr(err.message, "2 leaf links below 'world' (base, tool0)"));
    opt.base_link = "base_link";
    opt.tip_link = "tool0";
    assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_OK);
    assert_int_equal(m.joints, 6);
    assert_string_equal(m.name, "ur5e");
    assert_int_equal(axyb_model_builtin("ur5e", &ur, &err), AXYB_OK);
    for (int k = 0; k < 100; k++) {
        double q[6];
        for (int j = 0; j < 6; j++)
            q[j] = uniform(-M_PI, M_PI);
        axyb_transform A, B;
        assert_int_equal(axyb_fk(&m, q, 6, &A, &err), AXYB_OK);
        assert_int_equal(axyb_fk(&ur, q, 6, &B, &err), AXYB_OK);
        /* Rz(pi) B: x, y negated. */
        for (int c = 0; c < 3; c++) {
            assert_true(fabs(A.R[c] + B.R[c]) < 1e-9 && fabs(A.R[3 + c] + B.R[3 + c]) < 1e-9 &&
                        fabs(A.R[6 + c] - B.R[6 + c]) < 1e-9);
        }
        assert_true(fabs(A.t[0] + B.t[0]) < 1e-6 && fabs(A.t[1] + B.t[1]) < 1e-6 &&
                    fabs(A.t[2] - B.t[2]) < 1e-6);
    }
    free(text);
}

/* A URDF text with one joint of the chain replaced. */
static void expect_urdf_error(const char *text, axyb_status status, int line, const char *what)
{
    axyb_robot_model m;
    axyb_error err;
    assert_int_equal(axyb_urdf_parse(text, strlen(text), NULL, &m, &err), status);
    if (line >= 0)
        assert_int_equal(err.line, line);
    if (strstr(err.message, what) == NULL) {
        print_error("message '%s' lacks '%s'\n", err.message, what);
        fail();
    }
}

static void urdf_errors(void **state)
{
    (void)state;
    const char *head = "<robot name=\"r\">\n"
                       "  <link name=\"a\"/>\n"
                       "  <link name=\"b\"/>\n"
                       "  <link name=\"c\"/>\n";
    const char *tail = "  <joint name=\"j2\" type=\"revolute\">\n"
                       "    <parent link=\"b\"/><child link=\"c\"/>\n"
                       "    <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>\n"
                       "  </joint>\n"
                       "</robot>\n";
    static const struct {
        const char *joint;
        const char *what;
    } bad[] = {
        {"  <joint name=\"j1\" type=\"floating\">\n    <parent link=\"a\"/><child "
         "link=\"b\"/>\n  </joint>\n",
         "joint 'j1' is floating"},
        {"  <joint name=\"j1\" type=\"planar\">\n    <parent link=\"a\"/><child "
         "link=\"b\"/>\n  <axis xyz=\"0 0 1\"/>\n  </joint>\n",
         "joint 'j1' is planar"},
        {"  <joint name=\"j1\" type=\"revolute\">\n    <parent link=\"a\"/><child "
         "link=\"b\"/>\n    <limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>\n"
         "    <mimic joint=\"j2\" multiplier=\"2\"/>\n  </joint>\n",
         "joint 'j1' mimics 'j2'"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char text[2048];
        snprintf(text, sizeof text, "%s%s%s", head, bad[k].joint, tail);
        expect_urdf_error(text, AXYB_EPARSE, 5, bad[k].what);
    }
    /* Malformed XML: the line of the problem. */
    expect_urdf_error("<robot name=\"r\">\n  <link name=\"a\">\n  <link name=\"b\"/>\n</robot>\n",
                      AXYB_EPARSE, -1, "malformed XML");
    axyb_robot_model m;
    axyb_error err;
    const char *unclosed = "<robot name=\"r\">\n  <link name=\"a\"/>\n  <joint name=\"x\"\n";
    assert_int_equal(axyb_urdf_parse(unclosed, strlen(unclosed), NULL, &m, &err), AXYB_EPARSE);
    assert_true(err.line >= 3);
    assert_non_null(strstr(err.message, "malformed XML"));
    /* Well-formed XML, not a URDF, or one urdfdom refuses (its own reason kept). */
    expect_urdf_error("<html/>\n", AXYB_EPARSE, 1, "not a URDF");
    expect_urdf_error("<robot name=\"r\">\n  <link name=\"a\"/>\n  <joint name=\"j\" "
                      "type=\"revolute\">\n    <parent link=\"a\"/><child link=\"zz\"/>\n"
                      "  </joint>\n</robot>\n",
                      AXYB_EPARSE, 3, "invalid URDF: Joint [j] is of type REVOLUTE");
    /* A loop (here a joint from a link to itself; urdfdom would leak it) and two parents. */
    expect_urdf_error("<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n"
                      "  <joint name=\"j\" type=\"fixed\">\n    <parent link=\"a\"/><child "
                      "link=\"b\"/>\n  </joint>\n"
                      "  <joint name=\"k\" type=\"fixed\">\n    <parent link=\"b\"/><child "
                      "link=\"b\"/>\n  </joint>\n</robot>\n",
                      AXYB_EPARSE, 7, "child of two joints ('j' and 'k')");
    expect_urdf_error("<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n"
                      "  <joint name=\"j\" type=\"fixed\">\n    <parent link=\"b\"/><child "
                      "link=\"a\"/>\n  </joint>\n"
                      "  <joint name=\"k\" type=\"fixed\">\n    <parent link=\"a\"/><child "
                      "link=\"b\"/>\n  </joint>\n</robot>\n",
                      AXYB_EPARSE, -1, "closes a loop");
    expect_urdf_error("<robot name=\"r\">\n  <link name=\"a\"/>\n"
                      "  <joint name=\"k\" type=\"fixed\">\n    <parent link=\"a\"/><child "
                      "link=\"a\"/>\n  </joint>\n</robot>\n",
                      AXYB_EPARSE, 3, "joint 'k' closes a loop");
    /* Only fixed joints: nothing to model. */
    expect_urdf_error("<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n"
                      "  <joint name=\"j\" type=\"fixed\">\n    <parent link=\"a\"/><child "
                      "link=\"b\"/>\n  </joint>\n</robot>\n",
                      AXYB_EPARSE, -1, "no revolute");
    /* A NUL byte. */
    const char nul[] = "<robot>\0</robot>";
    assert_int_equal(axyb_urdf_parse(nul, sizeof nul - 1, NULL, &m, &err), AXYB_EPARSE);
}

static const char ini_model[] = "[robot]\n"
                                "name = test\n"
                                "convention = modified\n"
                                "length_unit = m\n"
                                "[joint1]\n"
                                "theta_deg = 10\n"
                                "d = 0.3\n"
                                "a = 0.1\n"
                                "alpha_deg = -90\n"
                                "beta_deg = 0.5\n"
                                "min_deg = -170\n"
                                "max_deg = 170\n"
                                "name = shoulder\n"
                                "[joint2]\n"
                                "type = prismatic\n"
                                "theta_rad = 0\n"
                                "d = 0.05\n"
                                "a = 0.2\n"
                                "alpha_rad = 0.2\n"
                                "beta_rad = -0.01\n"
                                "min = 0\n"
                                "max = 0.4\n";

static void ini_keys(void **state)
{
    (void)state;
    axyb_robot_model m;
    axyb_error err;
    axyb_model_options opt;
    axyb_model_options_default(&opt); /* data in mm: the file's metres scaled by 1000 */
    assert_int_equal(axyb_model_parse_opt(ini_model, strlen(ini_model), &opt, &m, &err), AXYB_OK);
    assert_true(fabs(m.link[0].d - 300.0) < 1e-12 && fabs(m.link[0].a - 100.0) < 1e-12);
    assert_true(fabs(m.link[0].beta - 0.5 * M_PI / 180) < 1e-15);
    assert_true(m.link[0].has_limits && fabs(m.link[0].q_max - 170 * M_PI / 180) < 1e-15);
    assert_string_equal(m.link[0].name, "shoulder");
    assert_true(fabs(m.link[1].q_max - 400.0) < 1e-12 && m.link[1].beta == -0.01);
    opt.length_unit = 1.0;
    assert_int_equal(axyb_model_parse_opt(ini_model, strlen(ini_model), &opt, &m, &err), AXYB_OK);
    assert_true(m.link[0].d == 0.3 && m.link[1].q_max == 0.4);
    /* Without length_unit the file is in mm; axyb_model_parse is for mm data. */
    const char *mm = "[robot]\nconvention = standard\n[joint1]\ntheta_rad = 0\nd = 5\na = 0\n"
                     "alpha_rad = 0\n";
    assert_int_equal(axyb_model_parse(mm, strlen(mm), &m, &err), AXYB_OK);
    assert_true(m.link[0].d == 5.0 && !m.link[0].has_limits && m.link[0].beta == 0.0);
    assert_int_equal(axyb_model_parse_opt(mm, strlen(mm), &opt, &m, &err), AXYB_OK);
    assert_true(fabs(m.link[0].d - 0.005) < 1e-18);

    /* Errors, FILE:LINE-ready. */
    static const struct {
        const char *tail;
        int line;
        const char *what;
    } bad[] = {
        {"length_unit = inch\n", 3, "length_unit 'inch' must be 'mm' or 'm'"},
        {"[joint1]\ntheta_rad = 0\nd = 0\na = 0\nalpha_rad = 0\nbeta = 1\n", 8,
         "'beta' needs its unit"},
        {"[joint1]\ntheta_rad = 0\nd = 0\na = 0\nalpha_rad = 0\nmin_deg = 1\n", 3,
         "has only one limit"},
        {"[joint1]\ntheta_rad = 0\nd = 0\na = 0\nalpha_rad = 0\nmin_deg = 1\nmax = 2\n", 9,
         "same form"},
        {"[joint1]\ntheta_rad = 0\nd = 0\na = 0\nalpha_rad = 0\nmin = 1\nmax = 2\n", 3,
         "limits of a revolute joint are angles"},
        {"[joint1]\ntheta_rad = 0\nd = 0\na = 0\nalpha_rad = 0\nmin_deg = 10\nmax_deg = 5\n", 3,
         "[joint1] limits min 0.174533 > max 0.0872665"},
        {"[joint1]\ntheta_rad = 0\nd = 0\na = 0\nalpha_rad = 0\nminimum = 3\n", 8,
         "unknown key 'minimum'"},
        {"[joint1]\ntheta_rad = 0\nd = 0\na = 0\nalpha_rad = 0\nbeta_rad = 1\nbeta_deg = 2\n", 9,
         "beta (beta_rad or beta_deg) given twice"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char text[512];
        snprintf(text, sizeof text, "[robot]\nconvention = standard\n%s", bad[k].tail);
        assert_int_equal(axyb_model_parse(text, strlen(text), &m, &err), AXYB_EPARSE);
        if (strstr(err.message, bad[k].what) == NULL || err.line != bad[k].line) {
            print_error("case %zu: line %d '%s', expected line %d '%s'\n", k, err.line, err.message,
                        bad[k].line, bad[k].what);
            fail();
        }
    }
}

static void builtin_units(void **state)
{
    (void)state;
    axyb_model_options opt;
    axyb_model_options_default(&opt);
    axyb_robot_model mm, m;
    axyb_error err;
    assert_int_equal(axyb_model_builtin_opt("ur10e", &opt, &mm, &err), AXYB_OK);
    opt.length_unit = 1.0;
    assert_int_equal(axyb_model_builtin_opt("ur10e", &opt, &m, &err), AXYB_OK);
    assert_true(fabs(m.link[1].a + 0.6127) < 1e-15 && fabs(mm.link[1].a + 612.7) < 1e-12);
    double metres;
    assert_int_equal(axyb_length_unit_parse("m", &metres, &err), AXYB_OK);
    assert_true(metres == 1.0);
    assert_int_equal(axyb_length_unit_parse("cm", &metres, &err), AXYB_EINVAL);
    assert_string_equal(axyb_length_unit_name(1e-3), "mm");
}

static void ini_writer_round_trip(void **state)
{
    (void)state;
    axyb_error err;
    const char *names[] = {"puma560", "ur5e", "panda"};
    for (int n = 0; n < 3; n++) {
        axyb_robot_model m, back;
        assert_int_equal(axyb_model_builtin(names[n], &m, &err), AXYB_OK);
        /* A calibrated-looking model: every parameter off nominal, a beta on each joint. */
        for (int j = 0; j < m.joints; j++) {
            m.link[j].theta += uniform(-0.01, 0.01);
            m.link[j].d += uniform(-0.5, 0.5);
            m.link[j].a += uniform(-0.5, 0.5);
            m.link[j].alpha += uniform(-0.01, 0.01);
            m.link[j].beta = uniform(-0.01, 0.01);
            snprintf(m.link[j].name, sizeof m.link[j].name, "axis %d", j + 1);
        }
        for (int u = 0; u < 2; u++) {
            const double unit = u == 0 ? 1e-3 : 1.0;
            axyb_model_options opt;
            axyb_model_options_default(&opt);
            opt.length_unit = unit;
            axyb_robot_model src = m;
            if (u == 1)
                assert_int_equal(axyb_model_builtin_opt(names[n], &opt, &src, &err), AXYB_OK);
            for (int j = 0; u == 1 && j < m.joints; j++) {
                src.link[j] = m.link[j];
                src.link[j].d *= 1e-3, src.link[j].a *= 1e-3;
            }
            char *ini = axyb_model_write_ini(&src, unit, &err);
            assert_non_null(ini);
            assert_non_null(strstr(ini, u == 0 ? "length_unit = mm" : "length_unit = m\n"));
            assert_non_null(strstr(ini, "beta_rad = "));
            assert_int_equal(axyb_model_parse_opt(ini, strlen(ini), &opt, &back, &err), AXYB_OK);
            assert_int_equal(back.joints, src.joints);
            assert_int_equal(back.convention, src.convention);
            assert_string_equal(back.link[0].name, "axis 1");
            for (int j = 0; j < src.joints; j++)
                assert_true(back.link[j].has_limits == src.link[j].has_limits &&
                            back.link[j].q_min == src.link[j].q_min &&
                            back.link[j].q_max == src.link[j].q_max &&
                            back.link[j].beta == src.link[j].beta);
            for (int k = 0; k < 20; k++) {
                double q[AXYB_MAX_JOINTS];
                for (int j = 0; j < src.joints; j++)
                    q[j] = uniform(-3, 3);
                assert_true(fk_diff_models(&src, &back, q, 1000.0 * unit / 1e-3) < 1e-12);
            }
            free(ini);
        }
    }
    /* A chain model has no DH table. */
    size_t len;
    char *text = slurp(MODELS "chain.urdf", &len);
    axyb_robot_model c;
    assert_int_equal(axyb_urdf_parse(text, len, NULL, &c, &err), AXYB_OK);
    assert_null(axyb_model_write_ini(&c, 1e-3, &err));
    assert_int_equal(err.status, AXYB_EINVAL);
    free(text);
}

/* Perturbs every geometric parameter of a chain model as a calibration would. */
static void perturb_chain(axyb_robot_model *m)
{
    for (int j = 0; j < m->joints; j++) {
        axyb_dh_link *l = &m->link[j];
        const double w[3] = {uniform(-0.01, 0.01), uniform(-0.01, 0.01), uniform(-0.01, 0.01)};
        double dR[9], R[9];
        axyb_rotation_exp(w, dR);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                R[3 * r + c] = 0;
                for (int k = 0; k < 3; k++)
                    R[3 * r + c] += l->origin.R[3 * r + k] * dR[3 * k + c];
            }
        memcpy(l->origin.R, R, sizeof R);
        for (int k = 0; k < 3; k++)
            l->origin.t[k] += uniform(-0.5, 0.5);
        double ax[3] = {l->axis[0] + uniform(-0.01, 0.01), l->axis[1] + uniform(-0.01, 0.01),
                        l->axis[2] + uniform(-0.01, 0.01)};
        const double n = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
        for (int k = 0; k < 3; k++)
            l->axis[k] = ax[k] / n;
        if (l->type == AXYB_JOINT_REVOLUTE)
            l->theta += uniform(-0.01, 0.01);
        else
            l->d += uniform(-0.5, 0.5);
    }
    const double w[3] = {0.004, -0.003, 0.002};
    double dR[9];
    axyb_rotation_exp(w, dR);
    axyb_transform d = {{0}, {0.3, -0.2, 0.1}}, t;
    memcpy(d.R, dR, sizeof dR);
    axyb_transform_compose(&m->tip, &d, &t);
    m->tip = t;
}

static void urdf_writer_round_trip(void **state)
{
    (void)state;
    const char *files[] = {MODELS "chain.urdf", MODELS "ur5e_like.urdf", MODELS "ur5e_ros.urdf"};
    for (int f = 0; f < 3; f++) {
        for (int u = 0; u < 2; u++) {
            size_t len;
            char *text = slurp(files[f], &len);
            axyb_model_options opt;
            axyb_model_options_default(&opt);
            opt.length_unit = u == 0 ? 1e-3 : 1.0;
            if (f >= 1)
                opt.tip_link = "tool0";
            if (f == 2)
                opt.base_link = "base_link";
            axyb_robot_model m, back;
            axyb_error err;
            assert_int_equal(axyb_urdf_parse(text, len, &opt, &m, &err), AXYB_OK);
            if (u == 1)
                for (int j = 0; j < m.joints; j++)
                    for (int k = 0; k < 3; k++)
                        m.link[j].origin.t[k] *= 1000.0; /* perturb in mm, below */
            perturb_chain(&m);
            if (u == 1) {
                for (int j = 0; j < m.joints; j++) {
                    for (int k = 0; k < 3; k++)
                        m.link[j].origin.t[k] /= 1000.0;
                    if (m.link[j].type == AXYB_JOINT_PRISMATIC)
                        m.link[j].d /= 1000.0;
                }
                for (int k = 0; k < 3; k++)
                    m.tip.t[k] /= 1000.0;
            }
            char *out = axyb_urdf_write_calibrated(text, len, &opt, &m, &err);
            if (out == NULL) {
                print_error("%s\n", err.message);
                fail();
            }
            /* The rest of the document is kept: comments, meshes, transmissions, gazebo. */
            if (f == 1) {
                assert_non_null(strstr(out, "ROS-Industrial base frame"));
                assert_non_null(strstr(out, "package://ur_description/meshes/ur5e/visual/"));
                assert_non_null(strstr(out, "transmission_interface/SimpleTransmission"));
                assert_non_null(strstr(out, "<selfCollide>true</selfCollide>"));
                assert_non_null(strstr(out, "rpy=\"0 0 3.141592653589793\""));
            } else if (f == 2) {
                assert_non_null(strstr(out, "ur_robot_driver/URPositionHardwareInterface"));
                assert_non_null(strstr(out, "REP-103 aligned"));
            } else {
                assert_non_null(strstr(out, "Gazebo/Orange"));
            }
            assert_int_equal(axyb_urdf_parse(out, strlen(out), &opt, &back, &err), AXYB_OK);
            assert_int_equal(back.joints, m.joints);
            for (int j = 0; j < m.joints; j++) {
                assert_string_equal(back.link[j].name, m.link[j].name);
                assert_int_equal(back.link[j].has_limits, m.link[j].has_limits);
            }
            const double scale = u == 0 ? 1000.0 : 1.0;
            for (int k = 0; k < 50; k++) {
                double q[AXYB_MAX_JOINTS];
                for (int j = 0; j < m.joints; j++)
                    q[j] = m.link[j].type == AXYB_JOINT_PRISMATIC ? uniform(0, 0.5) * scale
                                                                  : uniform(-2, 2);
                assert_true(fk_diff_models(&m, &back, q, scale) < 1e-12);
            }
            /* A tip at (and next to) pitch = 90 deg, where rpy is degenerate. */
            for (int g = 0; g < 2; g++) {
                const double w[3] = {0.0, M_PI / 2 - (g == 0 ? 0.0 : 1e-7), 0.0};
                const double z[3] = {0.0, 0.0, 0.3};
                double Ry[9], Rz[9];
                axyb_rotation_exp(w, Ry);
                axyb_rotation_exp(z, Rz);
                axyb_transform a = {{0}, {0}}, b = {{0}, {0.1, 0.2, 0.3}};
                memcpy(a.R, Ry, sizeof Ry);
                memcpy(b.R, Rz, sizeof Rz);
                axyb_transform_compose(&a, &b, &m.tip);
                free(out);
                out = axyb_urdf_write_calibrated(text, len, &opt, &m, &err);
                assert_non_null(out);
                assert_int_equal(axyb_urdf_parse(out, strlen(out), &opt, &back, &err), AXYB_OK);
                double q[AXYB_MAX_JOINTS] = {0};
                assert_true(fk_diff_models(&m, &back, q, scale) < 1e-12);
            }
            /* Written from another URDF's model: refused. */
            if (f == 1) {
                char *other = slurp(files[0], &len);
                assert_null(axyb_urdf_write_calibrated(other, len, NULL, &m, &err));
                assert_non_null(strstr(err.message, "does not come from this URDF"));
                free(other);
            }
            free(out);
            free(text);
        }
    }
}

/* A joint name longer than the model keeps (63 characters) still matches on writing. */
static void long_joint_name(void **state)
{
    (void)state;
    const char *text = "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n"
                       "  <link name=\"c\"/>\n  <joint name=\"j_0123456789012345678901234567890123"
                       "4567890123456789012345678901234567890\" type=\"continuous\">\n"
                       "    <parent link=\"a\"/><child link=\"b\"/>\n  </joint>\n"
                       "  <joint name=\"f\" type=\"fixed\">\n    <parent link=\"b\"/><child "
                       "link=\"c\"/>\n    <origin xyz=\"0 0 0.1\"/>\n  </joint>\n</robot>\n";
    axyb_robot_model m, back;
    axyb_error err;
    assert_int_equal(axyb_urdf_parse(text, strlen(text), NULL, &m, &err), AXYB_OK);
    assert_int_equal(strlen(m.link[0].name), 63);
    m.link[0].theta = 0.01;
    char *out = axyb_urdf_write_calibrated(text, strlen(text), NULL, &m, &err);
    assert_non_null(out);
    assert_int_equal(axyb_urdf_parse(out, strlen(out), NULL, &back, &err), AXYB_OK);
    const double q[1] = {0.5};
    assert_true(fk_diff_models(&m, &back, q, 1000.0) < 1e-12);
    free(out);
}

/* A URDF must be UTF-8: a multi-byte character cut short at the end of the text (TinyXML once
 * read past the buffer on it: fuzz_urdf) or a stray continuation byte is refused, naming the
 * line and the byte; well-formed UTF-8 (a degree sign in a comment) is read. */
static void not_utf8(void **state)
{
    (void)state;
    const char *good = "<robot name=\"r\">\n  <!-- 90\xC2\xB0 -->\n  <link name=\"a\"/>\n  <link "
                       "name=\"b\"/>\n  <joint name=\"j\" type=\"continuous\">\n    <parent "
                       "link=\"a\"/><child link=\"b\"/>\n  </joint>\n</robot>\n";
    axyb_robot_model m;
    axyb_error err;
    assert_int_equal(axyb_urdf_parse(good, strlen(good), NULL, &m, &err), AXYB_OK);
    const char *cut = "<robot name=\"r\">\n  <link name=\"\xE1\xE1";
    assert_int_equal(axyb_urdf_parse(cut, strlen(cut), NULL, &m, &err), AXYB_EPARSE);
    assert_non_null(strstr(err.message, "not UTF-8: byte 0xE1 at column 15"));
    assert_int_equal(err.line, 2);
    const char *stray = "<robot name=\"\xA9\"/>\n";
    assert_int_equal(axyb_urdf_parse(stray, strlen(stray), NULL, &m, &err), AXYB_EPARSE);
    assert_non_null(strstr(err.message, "byte 0xA9 at column 14"));
    const char *overlong = "<robot name=\"\xC0\xAF\"/>\n";
    assert_int_equal(axyb_urdf_parse(overlong, strlen(overlong), NULL, &m, &err), AXYB_EPARSE);
}

/* tools/solve/models/{ur5e,ur10e,panda}.ini (metres) read for mm data equal the built-ins. */
static void shipped_ini_models(void **state)
{
    (void)state;
    const char *names[] = {"ur5e", "ur10e", "panda"};
    for (int n = 0; n < 3; n++) {
        char path[256];
        snprintf(path, sizeof path, "%s/tools/solve/models/%s.ini", AXYB_SOURCE_DIR, names[n]);
        size_t len;
        char *text = slurp(path, &len);
        axyb_robot_model file, builtin;
        axyb_error err;
        assert_int_equal(axyb_model_load(path, text, len, NULL, &file, &err), AXYB_OK);
        assert_int_equal(axyb_model_builtin(names[n], &builtin, &err), AXYB_OK);
        assert_int_equal(file.joints, builtin.joints);
        assert_int_equal(file.convention, builtin.convention);
        for (int j = 0; j < file.joints; j++)
            assert_true(file.link[j].has_limits && builtin.link[j].has_limits &&
                        fabs(file.link[j].q_min - builtin.link[j].q_min) < 1e-15 &&
                        fabs(file.link[j].q_max - builtin.link[j].q_max) < 1e-15);
        for (int k = 0; k < 20; k++) {
            double q[AXYB_MAX_JOINTS];
            for (int j = 0; j < file.joints; j++)
                q[j] = uniform(-3, 3);
            assert_true(fk_diff_models(&file, &builtin, q, 1000.0) < 1e-12);
        }
        free(text);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(chain_urdf),
        cmocka_unit_test(ur_shaped_urdf),
        cmocka_unit_test(urdf_errors),
        cmocka_unit_test(ini_keys),
        cmocka_unit_test(builtin_units),
        cmocka_unit_test(ini_writer_round_trip),
        cmocka_unit_test(urdf_writer_round_trip),
        cmocka_unit_test(shipped_ini_models),
        cmocka_unit_test(long_joint_name),
        cmocka_unit_test(not_utf8),
        cmocka_unit_test(ros_ur_urdf),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
