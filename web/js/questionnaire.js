// Pure helpers for the participant page: questionnaire controls from an instrument definition, required-answer
// checks, phase titles. No DOM here (tested with node --test).

/**
 * The controls of an instrument: Likert items become radio groups (one option per scale point, labelled),
 * sliders become range inputs with their two anchors.
 * @param {{scale: {kind: string, minimum: number, maximum: number, step: number, labels: string[]}, items: Array<{id: string, text: string, left: string, right: string}>}} questionnaire
 */
export function itemControls(questionnaire) {
  const { scale } = questionnaire;
  return questionnaire.items.map((item) => {
    if (scale.kind === "likert") {
      const options = [];
      for (let v = scale.minimum; v <= scale.maximum; v += scale.step) {
        options.push({ value: v, label: scale.labels[(v - scale.minimum) / scale.step] ?? String(v) });
      }
      return { id: item.id, text: item.text, kind: "radio", options };
    }
    return { id: item.id, text: item.text, kind: "range", min: scale.minimum, max: scale.maximum, step: scale.step,
      left: item.left || String(scale.minimum), right: item.right || String(scale.maximum) };
  });
}

/** Ids of required items without an answer, in item order. */
export function missingItems(ids, answers) {
  return ids.filter((id) => answers[id] === undefined || answers[id] === null || answers[id] === "");
}

/**
 * Answers on their way to the server: the answers to one item go out one at a time, in the order given (so the last
 * one given is the one stored), different items in parallel; `idle()` lets "Continue" wait for every answer already
 * given before checking that each item is answered.
 * @returns {{push: (id: string, task: () => Promise<unknown>) => Promise<unknown>, idle: () => Promise<void>}}
 */
export function answerQueue() {
  const last = new Map(); // item id -> its last task, settled either way
  return {
    push(id, task) {
      const run = (last.get(id) ?? Promise.resolve()).then(task);
      last.set(id, run.then(() => {}, () => {}));
      return run;
    },
    idle: async () => { await Promise.all(last.values()); },
  };
}

/** A short title of where the participant is, without method names. */
export function phaseTitle(phase) {
  if (phase.kind === "game") return `Partner ${phase.block + 1} of ${phase.n_blocks} · kitchen ${phase.game + 1} of ${phase.n_games}`;
  if (phase.kind === "questionnaire") return phase.block === null ? "Questions about you" : `Questions after partner ${phase.block + 1} of ${phase.n_blocks}`;
  return { consent: "Consent", demographics: "About you", instructions: "How to play", practice: "Practice",
    waiting: "Waiting room", final: "Last questions", complete: "Thank you" }[phase.kind] ?? phase.kind;
}

/** The middle of a slider's scale, on a step (NASA-TLX: 50). */
export function sliderMiddle({ min, max, step }) {
  return min + Math.round((max - min) / 2 / step) * step;
}

/**
 * What a key press does to a slider item, or null when the key is not the slider's.
 *
 * An untouched slider shows no value. Its first arrow key (or Enter / Space) answers the middle of the scale without
 * moving, so the middle is as easy to give as any other answer; Home and End answer the ends. After that, arrows move
 * by one step and Page Up / Page Down by two, within the scale, as a native range input does.
 * @param {string} key KeyboardEvent.key
 * @param {number} value the slider's current value
 * @param {boolean} isAnswered whether the participant has answered this item
 * @param {{min: number, max: number, step: number}} scale
 * @returns {{value: number} | null}
 */
export function sliderKey(key, value, isAnswered, scale) {
  const { min, max, step } = scale;
  const moves = { ArrowRight: step, ArrowUp: step, ArrowLeft: -step, ArrowDown: -step, PageUp: 2 * step, PageDown: -2 * step };
  if (key === "Home") return { value: min };
  if (key === "End") return { value: max };
  if (key === "Enter" || key === " ") return { value: isAnswered ? value : sliderMiddle(scale) };
  if (!(key in moves)) return null;
  if (!isAnswered) return { value: sliderMiddle(scale) };
  return { value: Math.min(max, Math.max(min, value + moves[key])) };
}
