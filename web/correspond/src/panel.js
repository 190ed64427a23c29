// The side panel: markers per template segment, fixed components, the
// server's checks and the suggestion's notes. Plain DOM, rebuilt from the
// state on each change; the callbacks go back to main.js.

import { hexToCss, markerColor } from './colors.js';

// el('li', {class: 'x', dataset: {id: 3}, onclick}, child, 'text', ...)
export function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'dataset') Object.assign(node.dataset, value);
    else if (key.startsWith('on')) node.addEventListener(key.slice(2), value);
    else if (key === 'class') node.className = value;
    else if (key in node && key !== 'list') node[key] = value;
    else node.setAttribute(key, value === true ? '' : value);
  }
  for (const child of children.flat()) {
    if (child !== null && child !== undefined && child !== false) node.append(child);
  }
  return node;
}

// A segment with more markers than this shows the first ones and a count:
// tens of thousands of rows would make every edit slow.
const ROWS_PER_SEGMENT = 300;

// container: the markers element; segments: names in label order;
// segmentOfTemplate(t) -> label index or -1 (listed under unknownTitle);
// handlers: {select(id), rename(id, name), remove(id)}.
export function renderMarkers(container, state, { segments, segmentOfTemplate, unknownTitle, selectedId, handlers }) {
  // Keep the text being typed in a name field across the rebuild.
  const active = document.activeElement;
  const editing =
    active && active.dataset && active.dataset.testid === 'marker-name'
      ? active.closest('[data-id]')?.dataset.id
      : null;
  const caret = editing ? [active.selectionStart, active.selectionEnd] : null;

  const groups = segments.map(() => []);
  const unknown = [];
  state.pairs.forEach((pair, index) => {
    const label = segmentOfTemplate(pair.template);
    (label >= 0 ? groups[label] : unknown).push({ pair, index });
  });

  const row = ({ pair, index }) =>
    el(
      'li',
      {
        class: 'marker' + (pair.id === selectedId ? ' selected' : ''),
        dataset: { testid: 'marker-row', id: pair.id, index },
        onclick: (event) => {
          if (!event.target.closest('button')) handlers.select(pair.id);
        },
      },
      el('span', { class: 'swatch', style: `background: ${hexToCss(markerColor(pair.id))}` }),
      el('input', {
        type: 'text',
        value: pair.name,
        placeholder: '(unnamed)',
        spellcheck: false,
        title: 'marker name (Enter or leaving the field renames)',
        dataset: { testid: 'marker-name' },
        onfocus: () => handlers.select(pair.id),
        onchange: (event) => handlers.rename(pair.id, event.target.value),
        onkeydown: (event) => {
          if (event.key === 'Enter') event.target.blur();
          if (event.key === 'Escape') {
            event.target.value = pair.name;
            event.target.blur();
          }
        },
      }),
      pair.unsure ? el('span', { class: 'badge unsure', title: 'the suggestion is unsure of this pair' }, '?') : null,
      el('span', { class: 'badge issue', title: 'the checks warn about this marker' }, '!'),
      el('span', { class: 'indices', title: 'template triangle · scan triangle' }, `${pair.template} · ${pair.target}`),
      el(
        'button',
        {
          class: 'icon',
          title: 'delete this marker',
          dataset: { testid: 'marker-delete' },
          onclick: () => handlers.remove(pair.id),
        },
        '×',
      ),
    );

  const section = (title, items, label) =>
    el(
      'section',
      {
        class: 'segment' + (items.length === 0 ? ' empty' : ''),
        dataset: { testid: 'segment', segment: title, label },
      },
      el('h3', {}, el('span', { class: 'segment-name' }, title), el('span', { class: 'count' }, String(items.length))),
      items.length > 0
        ? el(
            'ul',
            {},
            items.slice(0, ROWS_PER_SEGMENT).map(row),
            items.length > ROWS_PER_SEGMENT
              ? el('li', { class: 'more' }, `… and ${items.length - ROWS_PER_SEGMENT} more`)
              : null,
          )
        : null,
    );

  container.replaceChildren(
    ...segments.map((name, label) => section(name, groups[label], label)),
    unknown.length > 0 ? section(unknownTitle, unknown, -1) : '',
  );

  if (editing) {
    const input = container.querySelector(`[data-id="${editing}"] [data-testid="marker-name"]`);
    if (input) {
      input.focus();
      input.setSelectionRange(...caret);
    }
  }
}

// Marks the rows of the pairs the checks warn about (ids: a Set).
export function markIssues(container, ids) {
  for (const row of container.querySelectorAll('[data-testid="marker-row"]')) {
    row.classList.toggle('has-issue', ids.has(Number(row.dataset.id)));
  }
}

export function selectRow(container, id, { scroll = false } = {}) {
  for (const row of container.querySelectorAll('[data-testid="marker-row"]')) {
    const selected = Number(row.dataset.id) === id;
    row.classList.toggle('selected', selected);
    if (selected && scroll) row.scrollIntoView({ block: 'nearest' });
  }
}

// fixed: the state's fixed entries; componentOf(triangle) -> number;
// handlers: {remove(id), focus(triangle)}.
export function renderFixed(container, fixed, { componentOf, handlers }) {
  if (fixed.length === 0) {
    container.replaceChildren(el('li', { class: 'none' }, 'none'));
    return;
  }
  container.replaceChildren(
    ...fixed.map((entry) => {
      const component = componentOf(entry.triangle);
      return el(
        'li',
        {
          class: 'fixed',
          dataset: { testid: 'fixed-row', id: entry.id },
          onclick: () => handlers.focus(entry.triangle),
        },
        el('span', { class: 'name' }, entry.name || '(unnamed)'),
        el(
          'span',
          { class: 'indices' },
          component >= 0
            ? `component ${component} · triangle ${entry.triangle}`
            : `triangle ${entry.triangle} (out of range)`,
        ),
        el(
          'button',
          {
            class: 'icon',
            title: 'move this component again',
            dataset: { testid: 'fixed-delete' },
            onclick: () => handlers.remove(entry.id),
          },
          '×',
        ),
      );
    }),
  );
}

// result: the answer of /api/check (or null while none); handlers:
// {warning(warning)} for a click on a warning.
export function renderChecks(container, statusElement, result, { handlers, pending }) {
  if (!result) {
    statusElement.textContent = pending ? 'checking…' : '';
    container.replaceChildren();
    return;
  }
  const errors = result.errors ?? [];
  const warnings = result.warnings ?? [];
  statusElement.className = 'check-status ' + (errors.length > 0 ? 'bad' : warnings.length > 0 ? 'warn' : 'good');
  statusElement.textContent =
    (result.ok && errors.length === 0 ? 'ok' : `${errors.length} error${errors.length === 1 ? '' : 's'}`) +
    `, ${warnings.length} warning${warnings.length === 1 ? '' : 's'}` +
    (pending ? ' (checking again…)' : '');
  container.replaceChildren(
    ...errors.map((message) => el('li', { class: 'error', dataset: { testid: 'check-error' } }, message)),
    ...warnings.map((warning) => {
      const target =
        warning.pair !== null && warning.pair !== undefined
          ? 'pair'
          : warning.triangle !== null && warning.triangle !== undefined
            ? 'triangle'
            : null;
      return el(
        'li',
        {
          class: 'warning' + (target ? ' clickable' : ''),
          dataset: { testid: 'warning', kind: warning.kind },
          title:
            target === 'pair'
              ? 'click to select this marker'
              : target === 'triangle'
                ? 'click to show this triangle'
                : undefined,
          onclick: target ? () => handlers.warning(warning) : undefined,
        },
        el('span', { class: 'kind' }, warning.kind.replaceAll('_', ' ')),
        ' ',
        warning.message,
      );
    }),
  );
}

export function renderNotes(section, list, notes) {
  section.hidden = notes.length === 0;
  list.replaceChildren(...notes.map((note) => el('li', {}, note)));
}
