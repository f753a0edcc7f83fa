//! CRC-16 with polynomial 0x8005, initial value 0, not reflected (the CRC of the Dynamixel
//! protocol 2.0, docs/decisions.md, test vector "Servo bus byte vectors": check value of "123456789" is 0xFEE8).

const POLY: u16 = 0x8005;

const TABLE: [u16; 256] = {
    let mut t = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = (i as u16) << 8;
        let mut b = 0;
        while b < 8 {
            c = if c & 0x8000 != 0 {
                (c << 1) ^ POLY
            } else {
                c << 1
            };
            b += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

/// The CRC of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    bytes.iter().fold(0u16, |crc, &b| {
        (crc << 8) ^ TABLE[usize::from(((crc >> 8) as u8) ^ b)]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_value_and_dynamixel_vectors() {
        assert_eq!(crc16(b"123456789"), 0xFEE8);
        // PING id 1: FF FF FD 00 01 03 00 01 | 19 4E (CRC little-endian on the wire).
        assert_eq!(
            crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01]),
            0x4E19
        );
        // WRITE id 1, address 116, value 512.
        let write = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03, 0x74, 0x00, 0x00, 0x02, 0x00, 0x00,
        ];
        assert_eq!(crc16(&write), 0x89CA);
    }
}
