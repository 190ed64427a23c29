// Undo and redo over immutable states (model.js). Each entry keeps the state
// and a label for the buttons' tooltips ("undo rename").

export class History {
  #past = [];
  #present;
  #future = [];
  #limit;
  #listeners = [];

  constructor(initial, limit = 200) {
    this.#present = { state: initial, label: '' };
    this.#limit = limit;
  }

  get state() {
    return this.#present.state;
  }

  get canUndo() {
    return this.#past.length > 0;
  }

  get canRedo() {
    return this.#future.length > 0;
  }

  // What undo and redo would take back or do again, for tooltips.
  get undoLabel() {
    return this.#present.label;
  }

  get redoLabel() {
    return this.#future.length > 0 ? this.#future[this.#future.length - 1].label : '';
  }

  onChange(listener) {
    this.#listeners.push(listener);
  }

  // Makes `state` the present one; `label` says what the edit did.
  push(state, label) {
    if (state === this.#present.state) return;
    this.#past.push(this.#present);
    if (this.#past.length > this.#limit) this.#past.shift();
    this.#present = { state, label };
    this.#future = [];
    this.#notify(label);
  }

  undo() {
    if (!this.canUndo) return false;
    this.#future.push(this.#present);
    this.#present = this.#past.pop();
    this.#notify('undo');
    return true;
  }

  redo() {
    if (!this.canRedo) return false;
    this.#past.push(this.#present);
    this.#present = this.#future.pop();
    this.#notify('redo');
    return true;
  }

  #notify(why) {
    for (const listener of this.#listeners) listener(this.#present.state, why);
  }
}
