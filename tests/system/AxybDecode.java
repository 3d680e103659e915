// Decodes, with the Java code lcm-gen generated (axyb_lcmtypes.jar), the messages axybd really
// published in an LCM log, the way lcm-spy does: the class is looked up by the fingerprint in
// the first 8 bytes of each message through lcm-spy's own LCMTypeDatabase, which scans the
// CLASSPATH. So this also proves the jar, on axyb-spy's CLASSPATH, makes every axyb channel
// decodable in lcm-spy.
//
// usage: java -cp <axyb-spy --print-classpath>:<dir of this class> AxybDecode LOG [MIN_PAIRS]
// Exit status 0 when every check passes.

import java.io.DataInputStream;
import java.io.ByteArrayInputStream;
import java.io.EOFException;
import java.util.TreeMap;

public class AxybDecode {
    static int failures = 0;

    static void fail(String what) {
        System.out.println("FAIL: " + what);
        failures++;
    }

    static boolean unit(double[] q) {
        double n = 0;
        for (double v : q)
            n += v * v;
        return Math.abs(Math.sqrt(n) - 1.0) < 1e-9;
    }

    public static void main(String[] args) throws Exception {
        int minPairs = args.length > 1 ? Integer.parseInt(args[1]) : 3;
        lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
        Class<?>[] types = {axyb.tracker_pose_t.class, axyb.joint_state_t.class,
                            axyb.pose_t.class, axyb.calibration_t.class,
                            axyb.daemon_status_t.class, axyb.command_t.class};
        for (Class<?> c : types) {
            long fp = c.getField("LCM_FINGERPRINT").getLong(null);
            if (db.getClassByFingerprint(fp) != c)
                fail("lcm-spy's type database does not find " + c.getName());
        }

        lcm.logging.Log log = new lcm.logging.Log(args[0], "r");
        TreeMap<String, Integer> counts = new TreeMap<>();
        axyb.calibration_t cal = null;
        axyb.daemon_status_t status = null;
        while (true) {
            lcm.logging.Log.Event ev;
            try {
                ev = log.readNext();
            } catch (EOFException e) {
                break;
            }
            counts.merge(ev.channel, 1, Integer::sum);
            if (!ev.channel.startsWith("AXYB_"))
                continue;
            long fp = new DataInputStream(new ByteArrayInputStream(ev.data)).readLong();
            Class<?> c = db.getClassByFingerprint(fp);
            if (c == null) {
                fail("event " + ev.eventNumber + " on " + ev.channel + ": unknown fingerprint");
                continue;
            }
            Object m = c.getConstructor(byte[].class).newInstance((Object) ev.data);
            if (m instanceof axyb.calibration_t) {
                cal = (axyb.calibration_t) m;
                if (!unit(cal.tool_in_flange.orientation) || !unit(cal.base_in_world.orientation))
                    fail("event " + ev.eventNumber + ": calibration quaternion not unit");
                if (cal.residual_position.length != cal.num_residuals
                    || cal.outlier.length != cal.num_residuals)
                    fail("event " + ev.eventNumber + ": residual arrays do not match");
            } else if (m instanceof axyb.daemon_status_t) {
                status = (axyb.daemon_status_t) m;
            } else if (m instanceof axyb.joint_state_t) {
                if (((axyb.joint_state_t) m).num_joints != 6)
                    fail("event " + ev.eventNumber + ": joint state without 6 joints");
            }
        }
        log.close();
        System.out.println("events per channel: " + counts);
        if (cal == null) {
            fail("no AXYB_CALIBRATION message in the log");
        } else {
            double[] t = cal.tool_in_flange.position;
            double[] truth = {9.190, 5.397, 62.628}; // eq. (41b), the simulated cell's default
            double e = Math.sqrt(Math.pow(t[0] - truth[0], 2) + Math.pow(t[1] - truth[1], 2)
                                 + Math.pow(t[2] - truth[2], 2));
            System.out.printf("last calibration: status %d, method %s, %d pairs, tool_in_flange"
                                  + " t = (%.4f, %.4f, %.4f) mm, error %.4f mm%n",
                              cal.status, cal.method, cal.num_pairs, t[0], t[1], t[2], e);
            if (cal.status != axyb.calibration_t.STATUS_OK)
                fail("last calibration status " + cal.status);
            if (cal.num_pairs < minPairs)
                fail("last calibration from " + cal.num_pairs + " pairs");
            if (e > 0.1)
                fail("tool_in_flange translation off by " + e + " mm");
        }
        if (status == null) {
            fail("no AXYB_STATUS message in the log");
        } else {
            System.out.printf("last status: %s, %d pairs%n", status.state, status.pairs);
            if (status.pairs < minPairs)
                fail("status reports " + status.pairs + " pairs");
        }
        System.exit(failures == 0 ? 0 : 1);
    }
}
