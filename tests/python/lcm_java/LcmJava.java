// Java side of tests/python/test_lcm_tools.py, run as a single-file program with the classpath of
// `make spy` (build/lcm_java/walking_lcmtypes.jar, lcm.jar, jchart2d.jar):
//
//   java -cp CP LcmJava.java --lcm-url=URL     (as `make spy SPY_MAIN=...LcmJava.java`)
//     starts lcm-spy (lcm.spy.Spy) in this JVM and, through LCM's Java API on the same URL, decodes
//     the first LCM_JAVA_PER_CHANNEL messages of every channel with the jar's classes. A second after
//     every channel of LCM_JAVA_CHANNELS had one (or after LCM_JAVA_TIMEOUT s) it double-clicks
//     (java.awt.Robot, i.e. X input) the spy's row of LCM_JAVA_OPEN to open its decoded view, writes
//     a PNG of the whole screen to LCM_JAVA_SCREENSHOT and exits.
//
// Output, one JSON object per line: {"ready": true} once subscribed; {"channel", "type", "hex",
// "reencoded_equal", "fields"} per decoded message; {"spy_row_before_open": {column: value}} per row
// of the spy's channel table before the double-click, {"spy_row": ...} at the screenshot;
// {"screenshot": path, "opened": bool}; {"done": true}.
import java.awt.*;
import java.awt.event.InputEvent;
import java.io.*;
import java.lang.reflect.*;
import java.util.*;
import java.util.List;
import java.util.jar.*;
import javax.imageio.ImageIO;
import javax.swing.*;
import javax.swing.table.TableModel;
import lcm.lcm.*;

public class LcmJava {
    static final Map<Long, Class<?>> TYPES = new HashMap<>();
    static final Map<String, Integer> DECODED = new HashMap<>();
    static int perChannel = 3;

    static String env(String k, String d) {
        String v = System.getenv(k);
        return v == null || v.isEmpty() ? d : v;
    }

    /** Every LCM type class in the jar on the class path named walking_lcmtypes.jar, by fingerprint. */
    static void loadTypes() throws Exception {
        for (String p : System.getProperty("java.class.path").split(File.pathSeparator)) {
            if (!p.endsWith("walking_lcmtypes.jar")) continue;
            try (JarFile jar = new JarFile(p)) {
                for (JarEntry e : Collections.list(jar.entries())) {
                    String n = e.getName();
                    if (!n.endsWith(".class") || n.contains("$")) continue;
                    Class<?> c = Class.forName(n.substring(0, n.length() - 6).replace('/', '.'));
                    if (LCMEncodable.class.isAssignableFrom(c)) TYPES.put(c.getField("LCM_FINGERPRINT").getLong(null), c);
                }
            }
        }
        if (TYPES.isEmpty()) throw new IllegalStateException("no walking_lcmtypes.jar with LCM types on the class path");
    }

    static String quote(String s) {
        StringBuilder b = new StringBuilder("\"");
        for (char ch : s.toCharArray()) {
            if (ch == '"' || ch == '\\') b.append('\\').append(ch);
            else if (ch < 0x20) b.append(String.format("\\u%04x", (int) ch));
            else b.append(ch);
        }
        return b.append('"').toString();
    }

    /** JSON of a decoded value: public instance fields of LCM types, arrays, numbers, strings. */
    static String json(Object v) throws IllegalAccessException {
        if (v == null) return "null";
        if (v instanceof String) return quote((String) v);
        if (v instanceof Boolean || v instanceof Number) return v.toString();
        if (v.getClass().isArray()) {
            StringBuilder b = new StringBuilder("[");
            for (int i = 0; i < Array.getLength(v); i++) b.append(i > 0 ? "," : "").append(json(Array.get(v, i)));
            return b.append(']').toString();
        }
        StringBuilder b = new StringBuilder("{");
        boolean first = true;
        for (Field f : v.getClass().getFields()) {
            if (Modifier.isStatic(f.getModifiers())) continue;
            b.append(first ? "" : ",").append(quote(f.getName())).append(':').append(json(f.get(v)));
            first = false;
        }
        return b.append('}').toString();
    }

    static synchronized void decode(String channel, byte[] data) {
        int n = DECODED.getOrDefault(channel, 0);
        if (n >= perChannel) return;
        DECODED.put(channel, n + 1);
        try {
            long fp = new DataInputStream(new ByteArrayInputStream(data)).readLong();
            Class<?> c = TYPES.get(fp);
            if (c == null) {
                System.out.println("{\"channel\":" + quote(channel) + ",\"type\":null}");
                return;
            }
            Object msg = c.getConstructor(byte[].class).newInstance((Object) data);
            LCMDataOutputStream out = new LCMDataOutputStream();
            ((LCMEncodable) msg).encode(out);
            boolean same = Arrays.equals(Arrays.copyOf(out.getBuffer(), out.size()), data);
            System.out.println("{\"channel\":" + quote(channel) + ",\"type\":" + quote(c.getName()) + ",\"hex\":"
                + quote(HexFormat.of().formatHex(data)) + ",\"reencoded_equal\":" + same + ",\"fields\":" + json(msg) + "}");
        } catch (Exception e) {
            System.out.println("{\"channel\":" + quote(channel) + ",\"error\":" + quote(e.toString()) + "}");
        }
    }

    static synchronized boolean seen(List<String> channels) {
        for (String c : channels) if (DECODED.getOrDefault(c, 0) < 1) return false;
        return true;
    }

    static <T extends Component> T find(Container root, Class<T> cls) {
        for (Component c : root.getComponents()) {
            if (cls.isInstance(c)) return cls.cast(c);
            if (c instanceof Container) {
                T t = find((Container) c, cls);
                if (t != null) return t;
            }
        }
        return null;
    }

    static JTable spyTable() {
        for (Frame f : Frame.getFrames()) {
            JTable t = find(f, JTable.class);
            if (t != null) return t;
        }
        return null;
    }

    static int column(TableModel m, String name) {
        for (int i = 0; i < m.getColumnCount(); i++) if (m.getColumnName(i).equalsIgnoreCase(name)) return i;
        return -1;
    }

    /** One line {tag: {column: value}} per row of the spy's channel table. */
    static void rows(String tag) throws Exception {
        SwingUtilities.invokeAndWait(() -> {
            TableModel m = spyTable().getModel();
            for (int r = 0; r < m.getRowCount(); r++) {
                StringBuilder b = new StringBuilder("{" + quote(tag) + ":{");
                for (int c = 0; c < m.getColumnCount(); c++) {
                    b.append(c > 0 ? "," : "").append(quote(m.getColumnName(c))).append(':')
                        .append(quote(String.valueOf(m.getValueAt(r, c)).trim()));
                }
                System.out.println(b.append("}}"));
            }
        });
    }

    public static void main(String[] args) throws Exception {
        loadTypes();
        perChannel = Integer.parseInt(env("LCM_JAVA_PER_CHANNEL", "3"));
        String url = null;
        for (String a : args) {
            if (a.startsWith("--lcm-url=")) url = a.substring(10);
        }
        if (url == null) throw new IllegalArgumentException("usage: LcmJava.java --lcm-url=URL");
        lcm.spy.Spy.main(new String[] {"--lcm-url=" + url});
        LCM lc = new LCM(url);
        lc.subscribeAll((LCM l, String channel, LCMDataInputStream ins) -> {
            try {
                byte[] data = new byte[ins.available()];
                ins.readFully(data);
                decode(channel, data);
            } catch (IOException e) {
                System.out.println("{\"channel\":" + quote(channel) + ",\"error\":" + quote(e.toString()) + "}");
            }
        });
        System.out.println("{\"ready\":true}");
        System.out.flush();
        List<String> channels = Arrays.asList(env("LCM_JAVA_CHANNELS", "").split(","));
        long deadline = System.currentTimeMillis() + 1000L * Long.parseLong(env("LCM_JAVA_TIMEOUT", "60"));
        while (!seen(channels) && System.currentTimeMillis() < deadline) Thread.sleep(50);
        Thread.sleep(1000); // more messages of the busy channels; the spy's rates (updated every second)

        rows("spy_row_before_open");
        // the spy's row of LCM_JAVA_OPEN, double-clicked with real (XTest) mouse events
        String open = env("LCM_JAVA_OPEN", "ROBOT_STATE");
        Robot robot = new Robot();
        Point[] at = new Point[1];
        SwingUtilities.invokeAndWait(() -> {
            JTable t = spyTable();
            Window w = SwingUtilities.getWindowAncestor(t);
            w.setBounds(0, 0, 1000, 330);
            w.validate();
        });
        Thread.sleep(500);
        SwingUtilities.invokeAndWait(() -> {
            JTable t = spyTable();
            int ch = column(t.getModel(), "Channel");
            for (int r = 0; r < t.getRowCount(); r++) {
                if (open.equals(t.getValueAt(r, t.convertColumnIndexToView(ch)))) {
                    Rectangle cell = t.getCellRect(r, 0, true);
                    Point p = t.getLocationOnScreen();
                    at[0] = new Point(p.x + cell.x + cell.width / 2, p.y + cell.y + cell.height / 2);
                }
            }
        });
        if (at[0] != null) {
            robot.mouseMove(at[0].x, at[0].y);
            for (int k = 0; k < 2; k++) {
                robot.mousePress(InputEvent.BUTTON1_DOWN_MASK);
                robot.mouseRelease(InputEvent.BUTTON1_DOWN_MASK);
            }
            Thread.sleep(1500);
            SwingUtilities.invokeAndWait(() -> {
                Window main = SwingUtilities.getWindowAncestor(spyTable());
                for (Window w : Window.getWindows()) {
                    if (w != main && w.isShowing()) w.setBounds(0, 340, 1000, 660);
                }
            });
            Thread.sleep(1500);
        }
        rows("spy_row");
        String shot = env("LCM_JAVA_SCREENSHOT", "spy.png");
        Rectangle screen = new Rectangle(Toolkit.getDefaultToolkit().getScreenSize());
        ImageIO.write(robot.createScreenCapture(screen), "png", new File(shot));
        System.out.println("{\"screenshot\":" + quote(shot) + ",\"opened\":" + (at[0] != null) + "}");
        System.out.println("{\"done\":true}");
        System.out.flush();
        System.exit(0);
    }
}
