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

    /// Whether `given` is this secret, compared in constant time (HMACs of one message under
    /// both keys, compared by `verify_slice`): for a token or a secret typed into the live view.
    pub fn matches(&self, given: &[u8]) -> bool {
        let tag = |key: &[u8]| {
            let mut mac = HmacSha256::new_from_slice(key).expect("HMAC takes any key length");
            mac.update(b"rigmap: is this the secret?");
            mac
        };
        let theirs = tag(given).finalize().into_bytes();
        tag(&self.0).verify_slice(&theirs).is_ok()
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

    #[test]
    fn a_secret_matches_itself_only() {
        let s = Secret::new(b"sixteen bytes long".to_vec());
        assert!(s.matches(b"sixteen bytes long"));
        assert!(!s.matches(b"sixteen bytes lonG"));
        assert!(!s.matches(b""));
    }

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
