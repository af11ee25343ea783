"""The optional reasoning stack (Appendix K): a vision-language model describes cited
failures, a prescription model labels them and writes the round's request, all over an
OpenAI-compatible server. No model ever produces a robot action."""
