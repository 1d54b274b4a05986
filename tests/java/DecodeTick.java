// Decodes an LCM-encoded fjlcm.tick_t (file given as argument) with the generated Java types, as
// lcm-spy does, and prints a few fields: tests/python/test_lcm.py compares them with Python's.
import fjlcm.tick_t;
import java.nio.file.Files;
import java.nio.file.Paths;

public class DecodeTick {
    public static void main(String[] args) throws Exception {
        byte[] data = Files.readAllBytes(Paths.get(args[0]));
        tick_t m = new tick_t(data);
        System.out.println(m.step + " " + m.t + " " + m.x_true[0] + " " + m.u_applied + " " + m.drive_state);
    }
}
