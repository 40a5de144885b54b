//! A minimal JSON writer into a reused buffer: numbers in their shortest round-trip form
//! (so f64 survive a parse bit for bit), non-finite numbers as `null`.

/// Appends JSON to a string; the caller places commas with [`Json::sep`].
#[derive(Default)]
pub struct Json {
    pub buf: String,
    first: Vec<bool>,
    ryu: ryu::Buffer,
}

impl Json {
    pub fn clear(&mut self) {
        self.buf.clear();
        self.first.clear();
    }

    fn sep(&mut self) {
        if let Some(f) = self.first.last_mut() {
            if !*f {
                self.buf.push(',');
            }
            *f = false;
        }
    }

    fn key(&mut self, k: &str) {
        self.sep();
        self.str_raw(k);
        self.buf.push(':');
    }

    fn str_raw(&mut self, s: &str) {
        self.buf.push('"');
        if !s.bytes().any(|b| b == b'"' || b == b'\\' || b < 0x20) {
            self.buf.push_str(s);
            self.buf.push('"');
            return;
        }
        for c in s.chars() {
            match c {
                '"' => self.buf.push_str("\\\""),
                '\\' => self.buf.push_str("\\\\"),
                '\n' => self.buf.push_str("\\n"),
                c if (c as u32) < 0x20 => self.buf.push_str(&format!("\\u{:04x}", c as u32)),
                c => self.buf.push(c),
            }
        }
        self.buf.push('"');
    }

    fn num_raw(&mut self, v: f64) {
        if v.is_finite() {
            let s = self.ryu.format_finite(v);
            self.buf.push_str(s);
        } else {
            self.buf.push_str("null");
        }
    }

    /// `{` as a value (in an array or at the top).
    pub fn open(&mut self) {
        self.sep();
        self.buf.push('{');
        self.first.push(true);
    }

    /// `"k":{`.
    pub fn open_key(&mut self, k: &str) {
        self.key(k);
        self.buf.push('{');
        self.first.push(true);
    }

    pub fn close(&mut self) {
        self.buf.push('}');
        self.first.pop();
    }

    /// `"k":[`.
    pub fn array_key(&mut self, k: &str) {
        self.key(k);
        self.buf.push('[');
        self.first.push(true);
    }

    pub fn close_array(&mut self) {
        self.buf.push(']');
        self.first.pop();
    }

    pub fn num(&mut self, k: &str, v: f64) {
        self.key(k);
        self.num_raw(v);
    }

    pub fn int(&mut self, k: &str, v: i64) {
        self.key(k);
        self.buf.push_str(itoa::Buffer::new().format(v));
    }

    pub fn bool(&mut self, k: &str, v: bool) {
        self.key(k);
        self.buf.push_str(if v { "true" } else { "false" });
    }

    pub fn string(&mut self, k: &str, v: &str) {
        self.key(k);
        self.str_raw(v);
    }

    /// `"k":{"sec":..,"nsec":..}` from nanoseconds.
    pub fn time(&mut self, k: &str, t_ns: i64) {
        self.open_key(k);
        self.int("sec", t_ns.div_euclid(1_000_000_000));
        self.int("nsec", t_ns.rem_euclid(1_000_000_000));
        self.close();
    }

    /// `"k":{"x":..,"y":..,"z":..}`.
    pub fn vec3(&mut self, k: &str, v: [f64; 3]) {
        self.open_key(k);
        self.num("x", v[0]);
        self.num("y", v[1]);
        self.num("z", v[2]);
        self.close();
    }

    /// `"k":{"x":..,"y":..,"z":..,"w":..}` from `[x, y, z, w]`.
    pub fn quat(&mut self, k: &str, q: [f64; 4]) {
        self.open_key(k);
        self.num("x", q[0]);
        self.num("y", q[1]);
        self.num("z", q[2]);
        self.num("w", q[3]);
        self.close();
    }

    /// `"k":{"r":..,"g":..,"b":..,"a":..}`.
    pub fn color(&mut self, k: &str, c: [f64; 4]) {
        self.open_key(k);
        self.num("r", c[0]);
        self.num("g", c[1]);
        self.num("b", c[2]);
        self.num("a", c[3]);
        self.close();
    }

    /// `"pose":{"position":..,"orientation":..}`.
    pub fn pose(&mut self, position: [f64; 3], q: [f64; 4]) {
        self.open_key("pose");
        self.vec3("position", position);
        self.quat("orientation", q);
        self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_structure_parses() {
        let mut j = Json::default();
        let xs = [
            0.1,
            -0.0,
            1e-300,
            123456.789e10,
            f64::MIN_POSITIVE,
            1.0 / 3.0,
        ];
        j.open();
        j.array_key("a");
        for x in xs {
            j.open();
            j.num("v", x);
            j.close();
        }
        j.close_array();
        j.string("s", "a \"q\"\n");
        j.num("nan", f64::NAN);
        j.time("t", 1_500_000_001);
        j.close();
        let v: serde_json::Value = serde_json::from_str(&j.buf).unwrap();
        for (i, x) in xs.iter().enumerate() {
            let back = v["a"][i]["v"].as_f64().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x}");
        }
        assert_eq!(v["s"], "a \"q\"\n");
        assert!(v["nan"].is_null());
        assert_eq!(v["t"]["sec"], 1);
        assert_eq!(v["t"]["nsec"], 500_000_001);
    }
}
