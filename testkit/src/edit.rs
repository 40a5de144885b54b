//! Checked edits of a scenario's (or a robot's) text in tests: an edit whose text is not
//! there fails the test, naming it, instead of leaving the test on the unedited scenario
//! (a change to a shipped file would otherwise make it test the default silently).

/// `edit(from, to)`: [`str::replace`] that requires `from` to occur.
pub trait Edit {
    /// The text with every `from` replaced by `to`; panics if there is no `from`.
    fn edit(&self, from: &str, to: &str) -> String;
}

impl Edit for str {
    #[track_caller]
    fn edit(&self, from: &str, to: &str) -> String {
        assert!(
            self.contains(from),
            "the edit of {from:?} did not take: the text has no {from:?} (was the shipped \
             file changed? edit the test to match it)"
        );
        self.replace(from, to)
    }
}

impl Edit for String {
    #[track_caller]
    fn edit(&self, from: &str, to: &str) -> String {
        self.as_str().edit(from, to)
    }
}

#[cfg(test)]
mod tests {
    use super::Edit;

    #[test]
    #[should_panic(expected = "did not take")]
    fn an_edit_that_finds_nothing_fails() {
        let _ = "duration_s = 60.0".edit("duration_s = 6.0", "duration_s = 1.0");
    }

    #[test]
    fn an_edit_replaces_every_occurrence() {
        assert_eq!("a = 1\nb = 1".edit("= 1", "= 2"), "a = 2\nb = 2");
    }
}
