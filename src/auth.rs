//! The shared secret that authenticates control messages (an HMAC-SHA256 over the address
//! and a time stamp): what `[service] secret` holds and `service::control` checks. It depends
//! on nothing else in rigmap, so the config can build it and the service use it.

type HmacSha256 = hmac::Hmac<sha2::Sha256>;

use hmac::{KeyInit, Mac};

/// The shared secret that authenticates control messages. Never printed.
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(Vec<u8>);

impl Secret {
    pub fn new(bytes: Vec<u8>) -> Secret {
        Secret(bytes)
    }

    /// The MAC of a message, as the sender computes it.
    pub fn sign(&self, address: &str, stamp_ms: i64) -> String {
        let mut mac = HmacSha256::new_from_slice(&self.0).expect("HMAC takes any key length");
        mac.update(format!("{address}\n{stamp_ms}").as_bytes());
        hex::encode(mac.finalize().into_bytes())
    }

    pub fn verify(&self, address: &str, stamp_ms: i64, mac_hex: &str) -> bool {
        let Ok(given) = hex::decode(mac_hex) else {
            return false;
        };
        let mut mac = HmacSha256::new_from_slice(&self.0).expect("HMAC takes any key length");
        mac.update(format!("{address}\n{stamp_ms}").as_bytes());
        mac.verify_slice(&given).is_ok()
    }
}

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Secret(…)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RFC 4231 test case 2: HMAC-SHA256 with key "Jefe".
    #[test]
    fn hmac_is_the_standard_one() {
        let mut mac = HmacSha256::new_from_slice(b"Jefe").unwrap();
        mac.update(b"what do ya want for nothing?");
        assert_eq!(
            hex::encode(mac.finalize().into_bytes()),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
    }
}
